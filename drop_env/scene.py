"""A Scene names everything a run needs; the engine builds only what it asks for."""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

from .network.spec import NetworkSpec
from .physics.forces import DAMPING_LAWS
from .physics.stability import Stability
from .physics.tableaus import TABLEAUS
from .checks import flag, integer, real

RECORDABLE = ("positions", "velocities", "energy", "phase")
STARTS = ("lattice", "relaxed")


@dataclass(frozen=True)
class Scene:
    """Model, integrator and recording of a run.

    Args:
        network: which network (rule and layer counts, or an edge list).
        damping: damping law, one of ``"axial"``, ``"relative"``, ``"paper-eq7"``,
            ``"none"`` (see :mod:`drop_env.physics.forces`).
        b: damping constant b′ of eq. 7.
        forcing: whether the radial forcing a′ sin φ ĉ_i acts (off: a′ is ignored and
            nothing of it is computed).
        integrator: a tableau name of :mod:`drop_env.physics.tableaus` (``"rk4"``, the
            paper's choice, ``"dopri5"``, ``"verlet"`` for undamped runs, ...).
        dt: the substep h (the paper uses 0.001). With ``adaptive`` it is the interval
            between the states a run reports (records, env steps): the integrator picks
            its own steps inside each interval and lands on its end.
        adaptive: step-size control by the tableau's embedded error estimate (``"dopri5"``
            or ``"bs32"``); each batch member picks its own steps.
        rtol, atol: the tolerances of that control: the estimated local error of every
            coordinate must stay below atol + rtol·|y|.
        start: ``"lattice"`` (layer k on radius k, pre-stressed) or ``"relaxed"`` (the
            static equilibrium of :func:`drop_env.relax`).
        record: what to record every ``record_every`` substeps, from ``RECORDABLE``;
            nothing is computed or stored for what is not named.
        record_every: substeps between recorded samples.
        stability: limits of blow-up detection.
    """

    network: NetworkSpec = field(default_factory=NetworkSpec)
    damping: str = "axial"
    b: float = 1.0
    forcing: bool = True
    integrator: str = "rk4"
    dt: float = 1.0e-3
    adaptive: bool = False
    rtol: float = 1.0e-6
    atol: float = 1.0e-9
    start: str = "lattice"
    record: tuple[str, ...] = ()
    record_every: int = 1
    stability: Stability = field(default_factory=Stability)

    def __post_init__(self):
        if not isinstance(self.network, NetworkSpec):
            raise ValueError(f"network={self.network!r} must be a NetworkSpec, e.g. NetworkSpec(rule='triangulated')")
        if self.damping not in DAMPING_LAWS:
            raise ValueError(f"unknown damping law {self.damping!r}; use one of {DAMPING_LAWS}")
        b = real("b", self.b, "give a finite number >= 0 (the paper uses b′ = 1)")
        if b < 0:
            raise ValueError(f"b={b!r} must be a finite number >= 0 (the paper uses b′ = 1)")
        self._set(b=b, forcing=flag("forcing", self.forcing))
        if self.integrator not in TABLEAUS:
            raise ValueError(f"unknown integrator {self.integrator!r}; use one of {tuple(TABLEAUS)}")
        dt = real("dt", self.dt, "give the step in (0, 0.1]; the paper uses 0.001")
        if not 0 < dt <= 0.1:
            raise ValueError(f"dt={dt!r} must lie in (0, 0.1]; the paper uses 0.001")
        self._set(dt=dt, adaptive=flag("adaptive", self.adaptive))
        tab = TABLEAUS[self.integrator]
        if self.adaptive and not tab.adaptive:
            pairs = tuple(n for n, t in TABLEAUS.items() if t.adaptive)
            raise ValueError(f"integrator {self.integrator!r} has no error estimate for adaptive=True; use one of {pairs}")
        for name in ("rtol", "atol"):
            tol = real(name, getattr(self, name), "give a tolerance in (0, 1), e.g. rtol=1e-6, atol=1e-9")
            if not 0 < tol < 1:
                raise ValueError(f"{name}={tol!r} must lie in (0, 1), e.g. rtol=1e-6, atol=1e-9")
            self._set(**{name: tol})
        if self.adaptive and self.rtol < 1e-13:
            warnings.warn(f"rtol={self.rtol!r} is below what float64 arithmetic resolves (~1e-13): the "
                          "error estimate is rounding noise, steps shrink until the run stops", stacklevel=3)
        if tab.position_forces_only and self.damping != "none":
            raise ValueError(f"integrator {self.integrator!r} needs forces that do not depend on velocity; "
                             f"use damping='none' (got {self.damping!r}) or another integrator")
        if self.start not in STARTS:
            raise ValueError(f"unknown start {self.start!r}; use one of {STARTS}")
        record = (self.record,) if isinstance(self.record, str) else tuple(self.record)
        unknown = [r for r in record if r not in RECORDABLE]
        if unknown:
            raise ValueError(f"cannot record {unknown[0]!r}; choose from {RECORDABLE}")
        object.__setattr__(self, "record", tuple(dict.fromkeys(record)))
        every = integer("record_every", self.record_every, "give the substeps between samples, e.g. 10")
        if every < 1:
            raise ValueError(f"record_every={every!r} must be an integer >= 1")
        self._set(record_every=every)
        if not isinstance(self.stability, Stability):
            raise ValueError(f"stability={self.stability!r} must be a Stability(...)")

    def _set(self, **values):
        """Store validated values (a frozen dataclass): plain Python numbers and flags."""
        for name, value in values.items():
            object.__setattr__(self, name, value)
