"""Fuzzing: random hard environment configurations and raw-kernel scenes, seeded.

Every configuration is built (a ValueError or TypeError naming the value is the only
acceptable refusal) and stepped with random, often out-of-range actions; every raw scene
starts compressed or displaced and is driven by a huge forcing. What must hold whatever
the input: no exception while running, no NaN or inf in any observation, reward or
numeric info entry, state or record, and a reason (with the substep) for every member
that stops. Sizes are kept small (at most 60 substeps a step, a few steps; adaptive
stepping, which resolves a huge forcing with ever smaller steps, gets a milder forcing and
one interval) so that the few hundred cases take about a minute on the numpy reference
backend, which needs no compilation; a share runs on the numba and torch backends too.
"""
from __future__ import annotations

import numpy as np
import pytest

import drop_env  # noqa: F401
from drop_env import NetworkSpec, Scene, Stability, build_kernel
from drop_env.envs import DropLockingEnv, DropLockingVectorEnv, DropPolygonEnv, DropPolygonVectorEnv
from drop_env.network.network import Network

pytestmark = pytest.mark.slow

N_ENV_CASES = 400
N_SCENES = 160
LAYERS = [(1, 8), (1, 8, 16), (1, 8, 16, 24), (1, 6, 12), (1, 3, 6), (1, 5, 9, 13), (1, 12, 24)]
RULES = ["triangulated", "sparse", "second-neighbours"]
DAMPINGS = ["axial", "relative", "paper-eq7", "none"]
FIXED = ["euler", "midpoint", "heun", "rk3", "rk4", "rk38", "rk6", "dop853", "bs32", "dopri5"]


def _pick(rng, options):
    return options[rng.integers(len(options))]


def _env_case(rng) -> tuple[type, dict]:
    polygon = rng.random() < 0.5
    vector = rng.random() < 0.5
    cls = {(True, False): DropPolygonEnv, (True, True): DropPolygonVectorEnv,
           (False, False): DropLockingEnv, (False, True): DropLockingVectorEnv}[polygon, vector]
    damping = _pick(rng, DAMPINGS)
    adaptive = rng.random() < 0.2
    integrator = _pick(rng, ["bs32", "dopri5"] if adaptive else FIXED + (["verlet"] if damping == "none" else []))
    dt = float(_pick(rng, [1e-4, 1e-3, 5e-3, 2e-2, 5e-2]))
    sample_every = int(_pick(rng, [1, 2, 5, 10]))
    n_sub = sample_every * int(rng.integers(1, max(2, 60 // sample_every + 1)))
    f_hi = float(_pick(rng, [0.5, 2.0, 20.0, 200.0]))
    f_hi = min(f_hi, 0.49 / (dt * sample_every))  # the config's own sampling limit (else a ValueError)
    kw = dict(
        layers=_pick(rng, LAYERS), rule=_pick(rng, RULES), damping=damping, b=float(_pick(rng, [0.0, 0.1, 1.0, 10.0])),
        integrator=integrator, dt=dt, adaptive=adaptive, rtol=float(_pick(rng, [1e-3, 1e-6, 1e-10])),
        start=_pick(rng, ["relaxed", "lattice"]), perturbation=float(_pick(rng, [0.0, 0.01, 0.3, 1.0])),
        control_interval=n_sub * dt, sample_every=sample_every,
        a_range=_pick(rng, [(0.0, 8.0), (0.0, 200.0), (100.0, 5000.0), (0.0, 1e6)]),
        f_range=(float(rng.uniform(0, 0.5) * f_hi), f_hi), obs_mode=_pick(rng, ["features", "full"]),
        control_cost=float(_pick(rng, [0.0, 0.5])),
        stability=_pick(rng, [Stability(), Stability(min_stretch=0.3, max_energy_growth=10.0)]),
        backend=_pick(rng, ["numpy"] * 8 + ["numba", "torch"]),
    )
    if kw["backend"] == "numba":  # the path the rest of the suite compiles anyway
        kw.update(integrator="rk4", damping="axial", adaptive=False)
    if adaptive:  # step-size control resolves a huge forcing with ever smaller steps: slow, not wrong
        kw.update(a_range=(0.0, 200.0), control_interval=sample_every * dt)
    if polygon and rng.random() < 0.5:
        kw["target_lobes"] = int(rng.integers(1, 7))
    if not polygon and rng.random() < 0.5:
        kw["target_ratio"] = int(_pick(rng, [1, 2, 4]))
    if vector:
        kw.update(num_envs=int(rng.integers(1, 4)), max_episode_steps=int(rng.integers(1, 4)))
    return cls, kw


def _finite_info(info: dict) -> bool:
    for key, value in info.items():
        if isinstance(value, dict):
            if not _finite_info(value):
                return False
        elif isinstance(value, np.ndarray) and value.dtype.kind in "fiub" and not np.all(np.isfinite(value)):
            return False
        elif isinstance(value, (float, np.floating)) and not np.isfinite(value):
            return False
    return True


def test_random_hard_env_configurations(measured):
    rng = np.random.default_rng(20261215)
    built = refused = steps = terminations = 0
    for case in range(N_ENV_CASES):
        cls, kw = _env_case(rng)
        try:
            env = cls(**kw)
        except (ValueError, TypeError) as e:  # refused: the message names the value
            assert "=" in str(e) or "'" in str(e), (case, kw, e)
            refused += 1
            continue
        built += 1
        vector = hasattr(env, "num_envs")
        obs, _ = env.reset(seed=case)
        assert np.all(np.isfinite(obs)), (case, kw)
        for _ in range(int(rng.integers(1, 7))):
            shape = (env.num_envs, 2) if vector else (2,)
            u = rng.uniform(-1.5, 1.5, shape).astype(np.float32)
            obs, reward, terminated, truncated, info = env.step(u)
            steps += 1
            assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward)), (case, kw)
            assert _finite_info(info), (case, kw)
            for i in np.flatnonzero(np.atleast_1d(terminated)):
                terminations += 1
                why = np.atleast_1d(info["instability"])[i]
                assert " at substep " in why, (case, kw, why)
            if not vector and (terminated or truncated):
                break
        env.close()
    measured["fuzz: env configurations"] = (f"{built} built and stepped ({steps} steps, {terminations} blow-ups "
                                            f"reported with a reason), {refused} refused with a named value")
    assert built >= 0.7 * N_ENV_CASES and terminations > 0


def test_random_raw_kernel_scenes_with_compressed_starts_and_huge_forcing(measured):
    rng = np.random.default_rng(7)
    stopped = members = 0
    for case in range(N_SCENES):
        damping = _pick(rng, DAMPINGS)
        adaptive = rng.random() < 0.2
        integrator = _pick(rng, ["bs32", "dopri5"] if adaptive else FIXED)
        record_every = int(_pick(rng, [1, 5, 20]))
        scene = Scene(network=NetworkSpec(rule=_pick(rng, RULES), layers=_pick(rng, LAYERS)), damping=damping,
                      b=float(_pick(rng, [0.0, 1.0, 10.0])), integrator=integrator,
                      dt=float(_pick(rng, [1e-3, 1e-2, 5e-2])), adaptive=adaptive, rtol=1e-6,
                      record=("positions", "velocities", "energy", "phase"), record_every=record_every,
                      start=_pick(rng, ["lattice", "relaxed"]))
        backend = _pick(rng, ["numpy"] * 6 + ["torch"] + (["numba"] if damping == "axial" and not adaptive
                                                            and integrator == "rk4" else []))
        kernel = build_kernel(scene, backend=backend)
        B = int(rng.integers(1, 5))
        net = Network.from_spec(scene.network)
        # compressed (every radius scaled down) or wildly displaced starts, some moving fast
        pos = net.positions[None] * rng.uniform(0.2, 1.0, (B, 1, 1)) + rng.normal(0, 0.3, (B, net.n_masses, 2))
        vel = rng.normal(0, float(_pick(rng, [0.0, 1.0, 50.0])), (B, net.n_masses, 2))
        state = kernel.initial_state(B, positions=pos, velocities=vel, phase=rng.uniform(0, 7, B))
        a = 10.0 ** rng.uniform(0, 3 if adaptive else 6, B)  # adaptive: see _env_case
        f = 10.0 ** rng.uniform(-2, 3, B)
        samples = 1 if adaptive else int(rng.integers(1, max(2, 60 // record_every)))
        roll = kernel.advance(state, record_every * samples, a, f)
        st = roll.state
        for name in ("positions", "velocities", "phase", "energy_ref", "step_size"):
            assert np.all(np.isfinite(getattr(st, name))), (case, name)
        for name, rec in roll.record.items():
            assert np.all(np.isfinite(rec)), (case, name)
        for ok, why in zip(st.alive, st.reasons()):
            members += 1
            if not ok:
                stopped += 1
                assert " at substep " in why, (case, why)
    measured["fuzz: raw kernel scenes"] = f"{N_SCENES} scenes, {members} members, {stopped} stopped with a reason"
    assert stopped > 0 and stopped < members
