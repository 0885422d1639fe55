"""Explicit Runge-Kutta methods as data: a Butcher tableau, looked up by name.

The state of the network is a pair (x, v) with x' = v and v' = a(x, v, t), so a tableau
may give the positions their own coefficients (a partitioned method). Stage s is

    V_s = v + h Σ_{j<s} a[s, j] A_j,     X_s = x + h Σ_{j<=s} a_x[s, j] V_j,

A_s = a(X_s, V_s, t + c_s h), and the step ends at x + h Σ b_x V_j, v + h Σ b A_j. For a
classical method a_x = a and b_x = b. The diagonal a_x[s, s] is allowed because V_s is
known before X_s: velocity Verlet is the partitioned method with X_2 = x + h V_2.

An embedded pair carries ``b_err`` = b − b̂, the weights of its error estimate; a method
whose last stage sits at the new state is FSAL (first same as last): that stage's
accelerations start the next step, so a step costs one evaluation less.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import dop853_coefficients as dp
from .phase import advanced_phase

@dataclass(frozen=True, eq=False)
class ButcherTableau:
    """c (s,), a (s, s) strictly lower triangular, b (s,); ``order`` is the classical order.

    Optional: ``a_x`` (s, s) lower triangular and ``b_x`` (s,), the position coefficients of
    a partitioned method; ``b_err`` (s,) with ``err_order``, the embedded error estimate;
    ``fsal``; ``position_forces_only``: the method is only valid when the accelerations do
    not depend on the velocities (undamped).
    """

    name: str
    order: int
    c: np.ndarray
    a: np.ndarray
    b: np.ndarray
    a_x: np.ndarray | None = None
    b_x: np.ndarray | None = None
    b_err: np.ndarray | None = None
    err_order: int | None = None
    fsal: bool = False
    position_forces_only: bool = False

    def __post_init__(self):
        s = len(self.b)
        for name in ("c", "a", "b", "a_x", "b_x", "b_err"):
            v = getattr(self, name)
            if v is None:
                continue
            v = np.array(v, dtype=float)
            want = (s, s) if name in ("a", "a_x") else (s,)
            if v.shape != want:
                raise ValueError(f"tableau {self.name!r}: {name} must have shape {want}, not {v.shape}")
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        if np.any(np.triu(self.a) != 0):
            raise ValueError(f"tableau {self.name!r}: a must be strictly lower triangular (explicit method)")
        if np.any(np.triu(self.a_pos, 1) != 0):
            raise ValueError(f"tableau {self.name!r}: a_x must be lower triangular (explicit method)")
        # The stage time c_s is the time of the stage positions.
        if not np.allclose(self.a_pos.sum(axis=1), self.c):
            raise ValueError(f"tableau {self.name!r}: rows of a (a_x if given) must sum to c")
        for name, w in (("b", self.b), ("b_x", self.b_pos)):
            if not np.isclose(w.sum(), 1.0):
                raise ValueError(f"tableau {self.name!r}: {name} must sum to 1 (consistency)")
        if (self.b_err is None) != (self.err_order is None):
            raise ValueError(f"tableau {self.name!r}: give b_err and err_order together")
        if self.b_err is not None and not np.isclose(self.b_err.sum(), 0.0):
            raise ValueError(f"tableau {self.name!r}: b_err = b − b̂ must sum to 0")
        if self.fsal:
            # The last stage must sit at the new state: its positions always, its
            # velocities too unless the forces do not read them.
            same_x = np.allclose(self.a_pos[-1], self.b_pos) and np.isclose(self.c[-1], 1.0)
            same_v = np.allclose(self.a[-1, :-1], self.b[:-1]) and self.b[-1] == 0
            if not (same_x and (same_v or self.position_forces_only)):
                raise ValueError(f"tableau {self.name!r}: fsal needs the last stage at the new state")

    @property
    def stages(self) -> int:
        return len(self.b)

    @property
    def a_pos(self) -> np.ndarray:
        """Position coefficients: a_x of a partitioned method, else a."""
        return self.a if self.a_x is None else self.a_x

    @property
    def b_pos(self) -> np.ndarray:
        return self.b if self.b_x is None else self.b_x

    @property
    def adaptive(self) -> bool:
        """Whether the tableau carries an embedded error estimate (step-size control)."""
        return self.b_err is not None

    @property
    def evals_per_step(self) -> int:
        """Force evaluations per accepted step, once the first step of a run is done."""
        return self.stages - int(self.fsal)


def _t(name, order, c, a, b, **extra):
    return ButcherTableau(name, order, np.array(c, float), np.array(a, float), np.array(b, float), **extra)


def _lower(rows):
    """A strictly lower triangular (s, s) array from its rows below the diagonal."""
    s = len(rows) + 1
    a = np.zeros((s, s))
    for i, row in enumerate(rows, start=1):
        a[i, :len(row)] = row
    return a


# Dormand and Prince (1980), the pair of MATLAB's ode45 and scipy's RK45: 5th order
# propagated, the 4th-order b̂ used only for the error estimate.
_DP_A = _lower([
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
])
_DP_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0])
_DP_BHAT = np.array([5179 / 57600, 0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])

# Bogacki and Shampine (1989), 3rd order with a 2nd-order estimate: the cheap pair.
_BS_A = _lower([[1 / 2], [0, 3 / 4], [2 / 9, 1 / 3, 4 / 9]])
_BS_B = np.array([2 / 9, 1 / 3, 4 / 9, 0])
_BS_BHAT = np.array([7 / 24, 1 / 4, 1 / 3, 1 / 8])

# Butcher's 7-stage method of order 6 (Butcher 1964, rational coefficients).
_RK6_A = _lower([
    [1 / 3],
    [0, 2 / 3],
    [1 / 12, 1 / 3, -1 / 12],
    [-1 / 16, 9 / 8, -3 / 16, -3 / 8],
    [0, 9 / 8, -3 / 8, -3 / 4, 1 / 2],
    [9 / 44, -9 / 11, 63 / 44, 18 / 11, 0, -16 / 11],
])
_RK6_B = np.array([11 / 120, 0, 27 / 40, 27 / 40, -4 / 15, -4 / 15, 11 / 120])

def _dop853():
    """The 8th-order method of Dormand and Prince's DOP853 (Hairer, Nørsett and Wanner,
    Solving ODEs I, II.10) used at a fixed step: its 12 stages and, as a 13th, the FSAL
    stage at the new state (coefficients in :mod:`.dop853_coefficients`). DOP853's own
    error estimate combines two embedded solutions and is not offered for adaptive
    stepping here."""
    s = dp.N_STAGES
    a = np.zeros((s + 1, s + 1))
    a[:s, :s] = dp.A
    a[s, :s] = dp.B
    c = np.append(dp.C, 1.0)
    return _t("dop853", 8, c, a, np.append(dp.B, 0.0), fsal=True)


TABLEAUS = {
    t.name: t
    for t in (
        _t("euler", 1, [0], [[0]], [1]),
        _t("midpoint", 2, [0, 0.5], [[0, 0], [0.5, 0]], [0, 1]),
        _t("heun", 2, [0, 1], [[0, 0], [1, 0]], [0.5, 0.5]),
        _t("rk3", 3, [0, 0.5, 1], [[0, 0, 0], [0.5, 0, 0], [-1, 2, 0]], [1 / 6, 2 / 3, 1 / 6]),
        _t("rk4", 4, [0, 0.5, 0.5, 1],
           [[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]],
           [1 / 6, 1 / 3, 1 / 3, 1 / 6]),
        _t("rk38", 4, [0, 1 / 3, 2 / 3, 1],
           [[0, 0, 0, 0], [1 / 3, 0, 0, 0], [-1 / 3, 1, 0, 0], [1, -1, 1, 0]],
           [1 / 8, 3 / 8, 3 / 8, 1 / 8]),
        _t("rk6", 6, _RK6_A.sum(axis=1), _RK6_A, _RK6_B),
        _t("bs32", 3, _BS_A.sum(axis=1), _BS_A, _BS_B, b_err=_BS_B - _BS_BHAT, err_order=2, fsal=True),
        _t("dopri5", 5, _DP_A.sum(axis=1), _DP_A, _DP_B, b_err=_DP_B - _DP_BHAT, err_order=4, fsal=True),
        _dop853(),
        # Velocity Verlet (kick, drift, kick): symplectic and of order 2 for x'' = a(x, t),
        # one force evaluation per step. V_2 = v + h/2 A_1, X_2 = x + h V_2,
        # v_new = V_2 + h/2 A_2; X_2 is the new position, so A_2 starts the next step.
        _t("verlet", 2, [0, 1], [[0, 0], [0.5, 0]], [0.5, 0.5],
           a_x=[[0, 0], [0, 1]], b_x=[0, 1], fsal=True, position_forces_only=True),
    )
}


def get_tableau(name: str) -> ButcherTableau:
    try:
        return TABLEAUS[name]
    except KeyError:
        raise ValueError(f"unknown integrator {name!r}; use one of {tuple(TABLEAUS)}") from None


def _weighted(base, h, weights, terms):
    """base + h Σ weights[j] terms[j], skipping zero weights."""
    out = base
    for w, t in zip(weights, terms):
        if w != 0.0:
            out = out + h * w * t
    return out


def rk_step(accel, x, v, phase, omega, h, tab: ButcherTableau, acc0=None):
    """One step of a (partitioned) explicit RK method for x' = v, v' = accel(x, v, φ),
    φ' = ω. ``h`` is a number or one step per member (B,); ``acc0`` the accelerations at
    (x, v) when already known (FSAL). Returns the new x, v, φ, the error estimate
    (ex, ev) of an embedded pair (else None) and the accelerations of every stage.

    Stage phases are wrapped like the state's phase, so the last stage of an FSAL method
    sees exactly the phase of the new state and its accelerations are those of the new
    state, bit for bit."""
    hb = np.asarray(h, dtype=float)
    hx = hb[..., None, None] if hb.ndim else hb
    V, A = [], []
    for s in range(tab.stages):
        Vs = _weighted(v, hx, tab.a[s, :s], A)
        Xs = _weighted(x, hx, tab.a_pos[s, :s + 1], V + [Vs])
        V.append(Vs)
        if s == 0 and acc0 is not None:
            A.append(acc0)
        else:
            A.append(accel(Xs, Vs, advanced_phase(phase, tab.c[s] * hb, omega, np.floor)))
    x_new = _weighted(x, hx, tab.b_pos, V)
    v_new = _weighted(v, hx, tab.b, A)
    err = None
    if tab.adaptive:
        err = (_weighted(0.0, hx, tab.b_err, V), _weighted(0.0, hx, tab.b_err, A))
    return x_new, v_new, advanced_phase(phase, hb, omega, np.floor), err, A
