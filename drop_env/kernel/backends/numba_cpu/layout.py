"""What the numba kernel passes between Python and its compiled code: named tuples of
arrays and numbers (numba compiles attribute access on them to plain field reads). They
are built by keyword and read by attribute, never by position: a field added to one
changes no other line.

A chunk of L members is held as one array of shape (4, N, L): x, y, vx, vy of every mass,
the members contiguous, so that every per-spring operation runs over L contiguous
members and vectorises.
"""
from __future__ import annotations

from collections import namedtuple

# The whole batch, in place: q (4, N, B) and the State's per-member arrays.
Batch = namedtuple("Batch", "q phase step status fail_step energy_ref rhs_evals step_size")
# Per member: the forcing amplitude a′ and angular frequency ω = 2π f′, the damping b′ and
# the spring stiffness k.
Drive = namedtuple("Drive", "amp omega damping stiffness")
# The network: spring ends (in matching order, unsigned), rest lengths and their
# inverses, the fixed masses and the corners (3, T) of the elements the fold test watches
# (none: no fold test).
Net = namedtuple("Net", "ei ej rest irest fixed corners")
# The tableau as data: stage rows over the step's weights for velocities (wv) and
# positions (wx), the stage times, the error weights, FSAL, the step-control exponent.
Tableau = namedtuple("Tableau", "wv wx c err fsal exponent")
# One call: substeps (intervals), the step dt, forcing on, the blow-up limits, the record
# spacing, members per chunk, the adaptive tolerances.
Call = namedtuple("Call", "n_steps dt forcing min_stretch max_growth every chunk rtol atol")
# The record buffers: positions and velocities (T, 2, N, B), energy and phase (T, B); a
# quantity not recorded has a buffer of no samples (T = 0). Then a ring reading
# (drop_env.kernel.reading): the ring's masses and reference radii (none: no reading),
# the members' sums, one column each of a (W, B) array, the strobe counts (B,), where each
# sum starts in a column (reading.offsets, 11 numbers), and scratch (2K + 8, B) for a
# sample's coefficients and per-member factors: the members innermost everywhere, so that
# the loops over a chunk's members vectorise.
Records = namedtuple("Records", "positions velocities energy phase ring ref sums n_strobes offsets scratch")
# What a force pass writes besides the accelerations, per member: a′ sin φ, and with the
# check the smallest spring stretch, the potential energy and the smallest element area;
# and, for a single member, each spring's force, d·d and 1/Δ (4, E).
Lanes = namedtuple("Lanes", "sin_amp min_lam pot min_area springs")
# A chunk's buffers: the state and the one before it (fixed steps) or at the end of the
# last whole interval (adaptive), the stage states and their accelerations, a trial state
# and its error estimate (adaptive); per member the phase, the phase kept with the
# previous state, a′, ω, b′, k, a stage phase, the kinetic and the last good energy, and for
# adaptive steps the step, the step tried, the time into the interval, the error sum,
# the energy kept, the intervals done and this pass's decisions.
Work = namedtuple("Work", "cur prev stages acc trial err lane ph prev_ph amp omega damp stiff sph kin last_e alive "
                          "h hi tau errsum kept_e done lands take back landed")
