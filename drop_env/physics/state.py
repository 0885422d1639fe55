"""The state of a batch of B networks, and what a run returns."""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .stability import OK, reason


@dataclass(eq=False)
class State:
    """Positions and velocities (B, N, 2), forcing phase φ (B,), and per member the number
    of substeps taken, its status (0 = running, else a code of
    :mod:`drop_env.physics.stability`), the substep at which it stopped (-1 while
    running), the energy at the start of its run, against which growth is measured,
    the force evaluations spent on it (the cost of its run), and the step size the
    integrator takes next (dt, or the adaptive control's proposal, carried across calls).
    With an adaptive scene a substep is one interval dt, however many steps it took."""

    positions: np.ndarray
    velocities: np.ndarray
    phase: np.ndarray
    step: np.ndarray
    status: np.ndarray
    fail_step: np.ndarray
    energy_ref: np.ndarray
    rhs_evals: np.ndarray
    step_size: np.ndarray
    dt: float

    @property
    def batch_size(self) -> int:
        return self.positions.shape[0]

    @property
    def time(self) -> np.ndarray:
        """Simulated time of each member (B,): its substep count times dt."""
        return self.step * self.dt

    @property
    def alive(self) -> np.ndarray:
        return self.status == OK

    def reasons(self) -> list[str]:
        """Why each member stopped ("ok" while running), with the substep."""
        return [
            "ok" if s == OK else f"{reason(s)} at substep {k}"
            for s, k in zip(self.status, self.fail_step)
        ]

    def copy(self) -> "State":
        return replace(self, **{f: getattr(self, f).copy() for f in _ARRAYS})

    def select(self, index) -> "State":
        """The members named by ``index`` (an int, slice or index array) as a new State."""
        idx = np.atleast_1d(np.arange(self.batch_size)[index])
        return replace(self, **{f: getattr(self, f)[idx].copy() for f in _ARRAYS})


_ARRAYS = ("positions", "velocities", "phase", "step", "status", "fail_step", "energy_ref", "rhs_evals", "step_size")


@dataclass(eq=False)
class Rollout:
    """The state after a run and what the scene asked to record.

    ``record`` maps each recorded name to an array with the batch first and the sample
    second: ``positions``/``velocities`` (B, T, N, 2), ``energy``/``phase`` (B, T).
    Samples are the states after every ``record_every`` substeps; ``sample_steps``
    (B, T) gives the substep count of each. A member that stopped repeats its last
    good state from then on, and those samples carry that state's substep count (its
    ``status`` says why it stopped). ``reading``: the sums of a RingReading over the
    call's samples (:mod:`drop_env.kernel.reading`), when one was given.
    """

    state: State
    record: dict[str, np.ndarray] = field(default_factory=dict)
    sample_steps: np.ndarray | None = None
    reading: dict | None = None
