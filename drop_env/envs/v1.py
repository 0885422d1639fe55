"""The v1 configuration of the drop environments: the same core and tasks as v0, with
the defaults the tongue map and the measurements of docs/ENVIRONMENTS.md chose.

v0 acts on a′ ∈ [0, 8], f′ ∈ [1, 2] for 100 time units, where constant forcing only
ever builds the 8-lobed drop. The tongue map (docs/TONGUES.md) puts the other polygons
at lower frequencies and shows they take hundreds of time units to build up, so v1 acts
on a lower box for longer, with a larger step (RK4 at dt = 0.04, checked against
dt = 0.001 by benchmarks/v1_step_check.py) and longer control intervals.
"""
from __future__ import annotations

from ..physics.stability import Stability

# Lobe counts and response ratios that some constant forcing in the v1 box holds
# (share or lock score >= 0.5 over an episode's last quarter): the targets baselines enumerate.
REACHABLE_LOBES = (4, 5, 7, 8, 9, 10)
REACHABLE_RATIOS = (1, 2, 4)

A_RANGE = (0.0, 6.0)
F_RANGE = (0.55, 1.0)
DT = 0.04
CONTROL_INTERVAL = 4.0  # 100 substeps of dt

# The control cost keeps the best reward off the box's edge (the 8-lobe share and the
# ratio-2 score still rise towards a′ = 6); folding, part of this box, ends an episode.
COMMON = dict(
    integrator="rk4", dt=DT, control_interval=CONTROL_INTERVAL, a_range=A_RANGE, f_range=F_RANGE,
    control_cost=0.1, instability_penalty=10.0, stability=Stability(detect_folding=True),
)

# Default targets: responses v0's box cannot reach, where a controller has something to
# win. 8 lobes is the lattice's own shape, which a constant forcing holds from the first
# steps (its episode mean is as high as its held share); 4 lobes has the widest tongue of
# the other shapes and the highest held share, but a constant takes a large part of the
# episode to build it up (docs/ENVIRONMENTS.md, the achievability table). Ratio 2 is the
# parametric (period-doubled) response; ratio 1 is the forcing's own period.
POLYGON = dict(COMMON, sample_every=2, target_lobes=4, success_threshold=0.5)
LOCKING = dict(COMMON, sample_every=1, target_ratio=2, success_threshold=0.5)
SHAPE = dict(COMMON, sample_every=2, goals=REACHABLE_LOBES, hold_range=(800.0, 1200.0), success_threshold=0.5)

# Polygons build over hundreds of time units; a shape episode holds two or three targets.
EPISODE_TIME = {"polygon": 600.0, "locking": 600.0, "shape": 3000.0}
MAX_EPISODE_STEPS = {name: round(t / CONTROL_INTERVAL) for name, t in EPISODE_TIME.items()}
