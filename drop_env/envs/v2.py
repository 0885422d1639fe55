"""The v2 configuration of the drop environments: v1's core, tasks, box and step, where the
drop's state decides the forcing and the observation says enough to act on it.

On v1 no policy beats the best open-loop forcing, for reasons of the tasks themselves
(docs/ENVIRONMENTS.md, v2): every episode starts from the same relaxed drop, so a
schedule indexed by time can do what any feedback does; the forcing that builds a shape
from rest may build nothing from another shape; and the observation holds the modes'
amplitudes but neither their phases nor the score the reward is made of. So v2 starts
from held shapes (:mod:`drop_env.envs.starts`), varies the damping and the stiffness per
episode or kicks the drop (:mod:`drop_env.envs.dynamics`), and observes what the last
interval measured (``obs_mode="interval"``, :mod:`drop_env.envs.interval`).
"""
from __future__ import annotations

from . import v1

# The constant (a′, f′) that holds each lobe count, from the tongue map
# (docs/data/tongues/tongues.npz, docs/TONGUES.md: RK4 dt = 0.04, 1000 time units from
# the relaxed start): per lobe count, among the cells inside the v1 box whose first start
# settles in it and whose second start settles in no other count, the one with the
# highest share (drop_env.analysis.tongue_report.holding_constants; re-derived from the
# map by tests/test_envs_v2.py). Data here, so that no env reads the checkout's docs.
HELD_CONSTANTS = ((4, 2.25, 0.91), (5, 2.25, 0.95), (7, 0.25, 0.67), (8, 6.0, 0.65), (9, 1.0, 0.76), (10, 1.0, 0.59))
HELD_LOBES = tuple(n for n, _, _ in HELD_CONSTANTS)

# Per-episode damping and stiffness of DropPolygon-v2 and the impulses of DropLocking-v2
# (docs/ENVIRONMENTS.md, v2, has what they do to the best constants).
B_RANGE = (0.5, 2.0)
STIFFNESS_RANGE = (0.95, 1.05)
IMPULSE_RATE = 1.0 / 100.0
IMPULSE_SIZE = (0.05, 0.2)

_COMMON = dict(v1.COMMON, obs_mode="interval", held_constants=HELD_CONSTANTS)

# DropPolygon-v2: build 4 lobes from a random held shape, not knowing the damping or the
# stiffness. DropLocking-v2: lock at ratio 2 from rest while impulses knock the drop off
# its response. DropShape-v2: follow switching targets from a random held shape, goals and
# achieved shares of one kind (the overlap reward).
POLYGON = dict(_COMMON, sample_every=2, target_lobes=4, success_threshold=0.5, start="random",
               b_range=B_RANGE, stiffness_range=STIFFNESS_RANGE)
LOCKING = dict(_COMMON, sample_every=1, target_ratio=2, success_threshold=0.5,
               impulse_rate=IMPULSE_RATE, impulse_size=IMPULSE_SIZE)
SHAPE = dict(_COMMON, sample_every=2, goals=v1.REACHABLE_LOBES, hold_range=(800.0, 1200.0), success_threshold=0.5,
             start="random", goal_reward="overlap")

EPISODE_TIME = dict(v1.EPISODE_TIME)
MAX_EPISODE_STEPS = dict(v1.MAX_EPISODE_STEPS)
