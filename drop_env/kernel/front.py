"""The Kernel front: a Scene turned into something that advances a batch of networks.

Every backend shares this front: validation of input, initial states, and the
bookkeeping of records. A backend only implements ``_advance``, which moves a State
(in place) by n substeps and fills the record buffers, checking every state it reaches
for blow-up (see :mod:`drop_env.physics.stability`).
"""
from __future__ import annotations

import numbers

import numpy as np

from ..network.network import Network
from ..scene import Scene
from ..physics.energy import total_energy
from ..physics.phase import wrap_phase
from ..physics.state import Rollout, State
from ..physics.tableaus import get_tableau
from .reading import RingReading
from .relax import relaxed_positions


def _as_batch(name: str, value, batch: int, hint: str, low: float | None = 0.0) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(batch, float(arr))
    if arr.shape != (batch,):
        raise ValueError(f"{name} has shape {arr.shape}; give a number or an array of shape ({batch},)")
    ok = np.isfinite(arr) & (arr >= (-np.inf if low is None else low))
    if not np.all(ok):
        bad = float(arr[~ok][0])  # a plain float reads as 'nan', not 'np.float64(nan)'
        bound = "" if low is None else f" >= {low:g}"
        raise ValueError(f"{name}={bad!r} is not a finite number{bound}; {hint}")
    return arr


def _rebuild(cls, scene, options):
    return cls(scene, **options)


class Kernel:
    """Advances B independent networks of one scene, each with its own a′ and f′."""

    backend = "abstract"
    # Whether the backend accumulates a RingReading as it stores samples (else the front
    # records the ring's samples and reduces them with the numpy reference).
    reads_rings = False

    def __init__(self, scene: Scene):
        if not isinstance(scene, Scene):
            raise ValueError(f"scene={scene!r} must be a drop_env.Scene")
        self.scene = scene
        self.network = Network.from_spec(scene.network)
        self.tableau = get_tableau(scene.integrator)

    def options(self) -> dict:
        """The keyword options this kernel was built with besides its scene: with the
        scene, all it is rebuilt from."""
        return {}

    def __reduce__(self):
        # A kernel is a function of its scene and options. What it builds from them (numba
        # entry points, torch tensors and graphs) is rebuilt where it is unpickled rather
        # than carried: compiled code pickled by value would be compiled again there,
        # without numba's cache.
        return (_rebuild, (type(self), self.scene, self.options()))

    @property
    def energy_growth_bound(self) -> float:
        """Energy a member may gain over its start before it counts as blown up: the
        stability's ``max_energy_growth`` per free mass."""
        return self.scene.stability.max_energy_growth * int((~self.network.fixed).sum())

    @property
    def start_positions(self) -> np.ndarray:
        if self.scene.start == "relaxed":
            return relaxed_positions(self.scene.network)
        return self.network.positions

    def initial_state(self, batch: int = 1, *, perturbation: float = 0.0, rng=None,
                      positions=None, velocities=None, phase=0.0, stiffness=None) -> State:
        """B members at rest at the scene's start (or at ``positions``), each free mass
        displaced by a draw from N(0, perturbation²) per coordinate from ``rng``. Their
        energy reference (what the energy-growth check measures from) is the energy at
        the spring ``stiffness`` they will be advanced with (None: 1; a number or (B,))."""
        if not isinstance(batch, numbers.Integral) or batch < 1:
            raise ValueError(f"batch={batch!r} must be an integer >= 1")
        n = self.network.n_masses
        pos = self.start_positions if positions is None else np.asarray(positions, dtype=float)
        if pos.shape == (n, 2):
            pos = np.broadcast_to(pos, (batch, n, 2))
        if pos.shape != (batch, n, 2):
            raise ValueError(f"positions have shape {pos.shape}; expected ({n}, 2) or ({batch}, {n}, 2)")
        pos = np.array(pos, dtype=float)
        vel = np.zeros_like(pos) if velocities is None else np.asarray(velocities, dtype=float)
        if vel.shape == (n, 2):
            vel = np.broadcast_to(vel, pos.shape)
        if vel.shape != pos.shape:
            raise ValueError(f"velocities have shape {vel.shape}; expected ({n}, 2) or ({batch}, {n}, 2)")
        vel = np.array(vel, dtype=float)
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
            raise ValueError("positions and velocities must be finite (no NaN or inf)")
        if not (np.isfinite(perturbation) and perturbation >= 0):
            raise ValueError(f"perturbation={perturbation!r} must be a finite number >= 0")
        if perturbation > 0:
            rng = np.random.default_rng(rng)
            pos[:, ~self.network.fixed] += rng.normal(0.0, perturbation, size=pos[:, ~self.network.fixed].shape)
        fixed = self.network.fixed
        pos[:, fixed] = self.network.positions[fixed]
        vel[:, fixed] = 0.0
        ph = wrap_phase(_as_batch("phase", phase, batch, "give the forcing phase in radians", low=None), np.floor)
        k = 1.0 if stiffness is None else self._stiffness(stiffness, batch)
        return State(
            positions=pos, velocities=vel, phase=ph,
            step=np.zeros(batch, np.int64), status=np.zeros(batch, np.int8),
            fail_step=np.full(batch, -1, np.int64),
            energy_ref=total_energy(pos, vel, self.network.edges, self.network.rest_lengths, k),
            rhs_evals=np.zeros(batch, np.int64), step_size=np.full(batch, float(self.scene.dt)),
            dt=self.scene.dt,
        )

    @staticmethod
    def _stiffness(value, batch: int) -> np.ndarray:
        k = _as_batch("stiffness", value, batch, "the spring stiffness is a positive factor, e.g. 1.0")
        if not np.all(k > 0):
            raise ValueError(f"stiffness={float(k[k <= 0][0])!r} is not a positive number; the spring stiffness is "
                             "a positive factor, e.g. 1.0")
        return k

    def advance(self, state: State, n_steps: int, a, f, b=None, stiffness=None,
                reading: RingReading | None = None) -> Rollout:
        """Advance every running member by ``n_steps`` substeps with forcing amplitude
        ``a`` (a′) and frequency ``f`` (f′, cycles per unit time), each a number or (B,).
        The forcing phase is integrated, so a change of f′ between calls never makes
        the force jump. ``b`` (damping b′, >= 0) and ``stiffness`` (k > 0, every
        spring's force and energy times k) are per member too, numbers or (B,); None:
        the scene's b′ and k = 1 (give the state the energy reference of its stiffness:
        ``initial_state(stiffness=...)``). With a ``reading``
        (:class:`drop_env.kernel.reading.RingReading`), its sums over the call's samples,
        one every ``record_every`` substeps, come back in the Rollout's ``reading``.
        Returns a new State and the records the scene asked for."""
        if not isinstance(state, State):
            raise ValueError(f"state must be a State from initial_state(), not {type(state).__name__}")
        n = self.network.n_masses
        B = state.batch_size
        if state.positions.shape != (B, n, 2) or state.velocities.shape != (B, n, 2):
            raise ValueError(f"state arrays have shape {state.positions.shape}; this scene's network needs (B, {n}, 2)")
        if state.dt != self.scene.dt:
            raise ValueError(f"state.dt={state.dt} differs from the scene's dt={self.scene.dt}; make the state with this kernel")
        if not isinstance(n_steps, numbers.Integral) or n_steps < 0:
            raise ValueError(f"n_steps={n_steps!r} must be an integer >= 0")
        every = self.scene.record_every
        if (self.scene.record or reading is not None) and n_steps % every:
            raise ValueError(f"n_steps={n_steps} is not a multiple of record_every={every}; make it one")
        if reading is not None and not isinstance(reading, RingReading):
            raise ValueError(f"reading must be a drop_env.kernel.reading.RingReading, not {type(reading).__name__}")
        if reading is not None and reading.network.spec != self.network.spec:
            raise ValueError("reading was made for another network; make it with this kernel's network "
                             "(kernel.network)")
        a = _as_batch("a", a, B, "a′ is the forcing amplitude, e.g. 4.8")
        f = _as_batch("f", f, B, "f′ is the forcing frequency, e.g. 1.38")
        b = _as_batch("b", self.scene.b if b is None else b, B, "b′ is the damping coefficient, e.g. 1.0")
        k = np.ones(B) if stiffness is None else self._stiffness(stiffness, B)
        out = state.copy()
        start = out.step.copy()
        n_samples = n_steps // every if self.scene.record else 0
        record = {name: self._buffer(name, B, n_samples) for name in self.scene.record}
        sums, extra = None, ()
        if reading is not None:
            T = n_steps // every
            sums = reading.buffers(B, reading.max_strobes(T, n_steps, self.scene.dt, f), out.positions, out.phase)
            if self.reads_rings:
                extra = (reading, sums)
            else:  # the samples the reference reduces, besides what the scene records
                record = {**{name: self._buffer(name, B, T) for name in ("positions", "phase")}, **record}
        self._advance(out, int(n_steps), a, 2 * np.pi * f, record, b, k, *extra)
        if reading is not None:
            if not self.reads_rings:
                reading.reduce_samples(sums, record["positions"], record["phase"])
                record = {name: record[name] for name in self.scene.record}
            sums = reading.collect(sums)
        # A stopped member's samples repeat its frozen state, and say so: they carry the
        # substep of that state, whichever call the member stopped in.
        steps = np.minimum(start[:, None] + every * np.arange(1, n_samples + 1)[None, :], out.step[:, None])
        return Rollout(out, record, steps if self.scene.record else None, sums)

    def _buffer(self, name: str, B: int, T: int) -> np.ndarray:
        if name in ("positions", "velocities"):
            return np.empty((B, T, self.network.n_masses, 2))
        return np.empty((B, T))

    def _advance(self, state: State, n_steps: int, a: np.ndarray, omega: np.ndarray, record: dict,
                 b: np.ndarray, stiffness: np.ndarray):
        """Move ``state`` by ``n_steps`` substeps in place, filling ``record``; ``a``, ``omega``
        (2π f′), ``b`` and ``stiffness`` are (B,)."""
        raise NotImplementedError
