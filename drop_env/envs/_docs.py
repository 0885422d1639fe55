"""The docstring sections both tasks share (action space, observation, episode end,
arguments), written once and spliced into each env's class docstring."""

ACTION = """
    ## Action space

    ``Box(-1, 1, (2,), float32)``: u = (u_a, u_f). Each is clipped to [-1, 1] (values
    outside are legal and clipped, NaN/inf or another shape raise ``ValueError``, a
    complex, boolean or string action ``TypeError``) and mapped linearly,
    a′ = a_min + (u_a + 1)/2 (a_max − a_min) and likewise f′ in ``f_range``. The forcing a′ sin φ ĉ_i then acts for one control interval
    (``control_interval`` of simulated time, ``round(control_interval / dt)`` substeps);
    φ advances by 2π f′ dt per substep and is continuous across steps, so a change of f′
    never makes the force jump.
"""

OBSERVATION = """
    ## Observation space

    ``obs_mode="features"`` (default), float32, for the default layers (1, 8, 16, 24) 30
    entries, in this order:

    | entries | meaning |
    |---|---|
    | L (=3) | mean radius of each ring minus its value at the equilibrium |
    | L (=3) | rate of the mean radius of each ring (mean of r·v / ‖r‖) |
    | n₂/2 + n₃/2 (=8+12) | polygon-mode amplitudes A_1..A_{n/2} of the two outer rings, deviations from the equilibrium radii (:func:`drop_env.observables.polygon_modes`) |
    | 2 | sin φ, cos φ of the forcing phase |
    | 2 | the current a′ and f′ (0, 0 after reset: the forcing is off until the first action) |

    ``obs_mode="full"``: positions (N×2), velocities (N×2) of all masses, then sin φ, cos φ,
    a′, f′ (4N + 4 entries). Every entry is clipped to ±1e6 so it stays finite in float32.
    ``reset(seed=...)`` starts at the ``start`` configuration (default: the static
    equilibrium, at rest until forced, rather than the pre-stressed lattice) with every
    free mass coordinate displaced by N(0, perturbation²), drawn from the env's
    ``np_random``, at rest and at phase 0.
"""

EPISODE_END = """
    ## Episode end

    - Termination: the kernel reports a numerical blow-up (non-finite state, a spring
      compressed below ``stability.min_stretch``, energy growth beyond
      ``stability.max_energy_growth``). The member is frozen at its last good state, so the
      final observation is finite; the reward of that step is ``−instability_penalty``
      (minus the control cost, no task reward) and ``info["instability"]`` says what
      happened and at which substep ("" while running).
    - Truncation: ``max_episode_steps`` (registered: 200 steps, 100 units of simulated
      time with the default control interval) by Gymnasium's ``TimeLimit``; the vector
      envs apply the same limit themselves, by its rule: the limit's step is truncated
      even when it also terminates (both flags True; the SB3 adapter's
      ``TimeLimit.truncated`` is then False, as SB3's own vector envs say).
"""

ARGUMENTS = """
    ## Arguments

    Physics and control (all keyword, :class:`drop_env.envs.config.EnvConfig`):
    ``rule="triangulated"``, ``layers=(1, 8, 16, 24)``, ``edges=None`` (with
    ``rule="custom"``), ``damping="axial"``, ``b=1.0``, ``integrator="rk4"``, ``dt=1e-3``,
    ``adaptive=False``, ``rtol=1e-6``, ``atol=1e-9`` (with ``adaptive`` a substep is one
    interval dt), ``start="relaxed"``, ``perturbation=0.01``, ``control_interval=0.5``,
    ``sample_every`` (substeps between the samples the reward uses: 50 for the polygon
    task, 10 for the locking task, whose strobes are interpolated between samples),
    ``a_range=(0.0, 8.0)``, ``f_range=(1.0, 2.0)`` (the paper's regime map),
    ``obs_mode="features"``, ``control_cost=0.0``, ``instability_penalty=10.0``,
    ``backend="numba"``, ``stability=Stability()``, ``render_size=(400, 400)``,
    ``render_mode=None | "rgb_array" | "human"``. An unknown keyword raises ``TypeError``,
    a bad value ``ValueError`` naming the accepted range (``TypeError`` for a value of the
    wrong type; numpy scalars are numbers).

    ``metadata["render_fps"]`` is one frame per control interval in simulated real time,
    ``max(1, round(1 / control_interval))``. ``"human"`` shows frames in a matplotlib
    window; where the backend opens none (Agg, no display) it raises ``ValueError``, and
    ``metadata["render_modes"]`` lists the modes that work. ``reset(options=...)`` takes
    None or a dict of known keys (the vector envs' ``reset_mask``); others raise.

    Vector envs (``gymnasium.make_vec(id, num_envs=n, vectorization_mode=
    "vector_entry_point")``) take the same keywords and ``autoreset_mode`` (NEXT_STEP,
    Gymnasium's default; SAME_STEP; DISABLED), step all n members in one kernel call, and
    give Gymnasium's ``_key`` info masks; seeded with s they equal Gymnasium's
    SyncVectorEnv over n single envs seeded s, s+1, ..., step by step. For
    stable-baselines3 use :func:`drop_env.envs.sb3.make_sb3_vec_env`.
"""


def v1_section(steps: int, time_units: float) -> str:
    """What the v1 configuration (:mod:`drop_env.envs.v1`) changes in the sections above."""
    return f"""
    ## v1 configuration

    The v1 ids are this environment with other defaults (``drop_env.envs.v1``; every one
    can still be given as a keyword): ``a_range=(0.0, 6.0)``, ``f_range=(0.55, 1.0)``
    (where the tongue map puts the 4-, 5-, 7-, 9- and 10-lobed polygons),
    ``integrator="rk4"``, ``dt=0.04``, ``control_interval=4.0`` (100 substeps),
    ``sample_every`` 2 (polygon and shape) or 1 (locking), ``control_cost=0.1``,
    ``instability_penalty=10.0``, ``stability=Stability(detect_folding=True)`` (a fold
    terminates with the penalty; ``info["instability"]`` starts with ``"folded"``), and
    ``success_threshold=0.5`` (``info["is_success"]``). Registered ``max_episode_steps``:
    {steps} ({time_units:g} time units), which replaces the 200 steps above.
    ``drop_env.envs.REACHABLE_LOBES`` and ``REACHABLE_RATIOS`` list the targets constant
    forcing holds in the v1 box (docs/ENVIRONMENTS.md).
"""
