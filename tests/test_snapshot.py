"""Cloning a state: a member restored into every member of a fresh vector env steps as
the original does, exactly, on every v1 and v2 id."""
import gymnasium as gym
import numpy as np
import pytest

import drop_env  # noqa: F401
from drop_env.envs.snapshot import Snapshot, member_data

# Short holds and frequent impulses, so that the compared steps hold goal switches and kicks.
CASES = [
    ("drop_env/DropPolygon-v1", {}, None),
    ("drop_env/DropLocking-v1", {}, None),
    ("drop_env/DropShape-v1", {"hold_range": (8.0, 20.0)}, "target_switched"),
    ("drop_env/DropPolygon-v2", {}, None),
    ("drop_env/DropLocking-v2", {"impulse_rate": 0.1}, "impulse"),
    ("drop_env/DropShape-v2", {"hold_range": (8.0, 20.0)}, "target_switched"),
]
N, CLONES, WARMUP, STEPS, MEMBER = 3, 4, 6, 24, 1

# The per-member data known today, by path from the core: the walk must find each of them
# (the task's where the task has it: its names are its own).
KNOWN_CORE = ["a", "f", "elapsed", "start_lobes", "rngs", "state.positions", "state.velocities", "state.phase",
              "state.step", "state.status", "state.fail_step", "state.energy_ref", "state.rhs_evals",
              "state.step_size", "dynamics.b", "dynamics.stiffness", "dynamics.next_kick", "dynamics.kicked",
              "dynamics.generators"]
KNOWN_TASK = ["task.measured", "task.buffer.values", "task.buffer.count", "task.buffer.last_phase",
              "task.buffer.last_x", "task.s2", "task.n_eval", "task.target", "task.steps_left", "task.switched",
              "task.achieved", "task.schedules", "task.polygon.measured"]


def make(env_id, n, kwargs):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def rows(obs, i):
    return {k: v[i] for k, v in obs.items()} if isinstance(obs, dict) else {"obs": obs[i]}


def resolve(core, dotted):
    obj = core
    for name in dotted.split("."):
        if not hasattr(obj, name):
            return None
        obj = getattr(obj, name)
    return obj


def actions(rng, n):
    """Varied forcings that do not fold the drop: a′ up to 2.4 (of 6)."""
    return np.stack([rng.uniform(-1, -0.2, n), rng.uniform(-1, 1, n)], axis=-1).astype(np.float32)


def running_env(env_id, kwargs):
    env = make(env_id, N, kwargs)
    env.reset(seed=11)
    rng = np.random.default_rng(3)
    for _ in range(WARMUP):
        env.step(actions(rng, N))
    return env, rng


def equal(a, b):
    if a is None:
        return b is None
    if isinstance(a, np.random.Generator):
        return isinstance(b, np.random.Generator) and a.bit_generator.state == b.bit_generator.state
    return np.array_equal(a, b)


@pytest.mark.parametrize("env_id,kwargs,event", CASES, ids=[c[0].split("/")[1] for c in CASES])
def test_clone_steps_as_the_original(env_id, kwargs, event):
    env, rng = running_env(env_id, kwargs)
    clone = make(env_id, CLONES, kwargs)
    clone.reset(seed=999)  # another state, overwritten by the restore
    clone.restore(env.snapshot(MEMBER), np.arange(CLONES))
    events = 0
    for _ in range(STEPS):
        u = actions(rng, N)
        obs, reward, term, trunc, info = env.step(u)
        obs2, reward2, term2, trunc2, info2 = clone.step(np.repeat(u[MEMBER:MEMBER + 1], CLONES, axis=0))
        assert not term[MEMBER]
        # the entries the member has (another member's reset brings keys of its own)
        keys = {k for k in info if not k.startswith("_") and info[f"_{k}"][MEMBER]}
        assert all({k for k in info2 if not k.startswith("_") and info2[f"_{k}"][j]} == keys for j in range(CLONES))
        for j in range(CLONES):
            mine, theirs = rows(obs, MEMBER), rows(obs2, j)
            assert all(np.array_equal(mine[k], theirs[k]) for k in mine)
            assert reward2[j] == reward[MEMBER] and term2[j] == term[MEMBER] and trunc2[j] == trunc[MEMBER]
            for k in keys:
                assert np.array_equal(info2[k][j], info[k][MEMBER]), k
        if event is not None:
            events += bool(np.asarray(info[event])[MEMBER])
    if event is not None:
        assert events >= 1, f"no {event} in the compared steps: the case does not test it"


@pytest.mark.parametrize("env_id,kwargs,event", CASES, ids=[c[0].split("/")[1] for c in CASES])
def test_restore_copies_every_per_member_array(env_id, kwargs, event):
    env, _ = running_env(env_id, kwargs)
    src = env.unwrapped.core
    clone = make(env_id, CLONES, kwargs)
    clone.reset(seed=999)
    dst = clone.unwrapped.core
    snap = env.snapshot(MEMBER)
    clone.restore(snap, [0, 2])
    walked = member_data(dst)
    assert set(walked) == set(snap.arrays) | set(snap.objects)
    task_known = [p for p in KNOWN_TASK if resolve(dst, p) is not None]
    # a task with per-member data has some of the known fields (the polygon task of v1 has none)
    assert task_known or not any(p[0] == "task" for p in walked), "update KNOWN_TASK"
    paths = {".".join(p) for p in walked}
    for dotted in KNOWN_CORE + task_known:
        assert dotted in paths, f"the walk misses {dotted}"
    for path in walked:
        s, d = resolve(src, ".".join(path)), resolve(dst, ".".join(path))
        for j in (0, 2):
            assert equal(d[j], s[MEMBER]), f"{'.'.join(path)}[{j}]"
        # the restored RNGs and generators are copies: stepping one does not move another
        if isinstance(s[MEMBER], np.random.Generator):
            assert d[0] is not d[2] and d[0] is not s[MEMBER]
    # a snapshot with one array left out is refused, not restored half
    dropped = Snapshot(snap.config, snap.task, 1, {p: a for p, a in snap.arrays.items() if p != ("elapsed",)},
                       snap.objects)
    with pytest.raises(ValueError, match="elapsed"):
        clone.restore(dropped, 1)


def test_snapshot_is_a_copy_and_restores_many_times():
    env, rng = running_env("drop_env/DropShape-v2", {})
    snap = env.snapshot([0, 2])
    assert snap.members == 2 and not snap.arrays[("state", "positions")].flags.writeable
    before = np.array(snap.arrays[("state", "positions")])
    env.step(actions(rng, N))
    assert np.array_equal(snap.arrays[("state", "positions")], before)  # stepping the env leaves it alone
    clone = make("drop_env/DropShape-v2", 4, {})
    clone.restore(snap, [3, 1])  # in order: member 0 into 3, member 2 into 1
    clone.restore(snap, [0, 2], source=[1, 1])
    pos = clone.unwrapped.core.state.positions
    assert np.array_equal(pos[3], before[0]) and np.array_equal(pos[1], before[1])
    assert np.array_equal(pos[0], before[1]) and np.array_equal(pos[2], before[1])


def test_single_env_snapshot_and_restore():
    env = gym.make("drop_env/DropShape-v2", hold_range=(8.0, 20.0))
    env.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(3):
        env.step(actions(rng, 1)[0])
    snap = env.unwrapped.snapshot()
    us = actions(rng, 5)
    first = [env.step(u)[:2] for u in us]
    after_reset = env.reset()[0]  # a reset without seed draws from the env's RNG
    env.unwrapped.restore(snap)
    again = [env.step(u)[:2] for u in us]
    for (o1, r1), (o2, r2) in zip(first, again):
        assert r1 == r2 and all(np.array_equal(o1[k], o2[k]) for k in o1)
    assert all(np.array_equal(after_reset[k], env.reset()[0][k]) for k in after_reset)


def test_wrong_configuration_is_refused():
    env, _ = running_env("drop_env/DropShape-v2", {})
    snap = env.snapshot(0)
    other = make("drop_env/DropShape-v2", 2, {"control_cost": 0.2})
    with pytest.raises(ValueError, match=r"control_cost=0\.1.*control_cost=0\.2.*same id and keyword") as e:
        other.restore(snap, 0)
    assert "\n" not in str(e.value)
    polygon = make("drop_env/DropPolygon-v2", 2, {})
    with pytest.raises(ValueError, match="ShapeTask.*PolygonTask"):
        polygon.restore(snap, 0)
    with pytest.raises(ValueError, match="source"):
        other_ok = make("drop_env/DropShape-v2", 2, {})
        other_ok.restore(snap, [0, 1], source=[0, 1])


def test_configuration_of_the_batch_length_is_not_member_data():
    n_masses = make("drop_env/DropShape-v2", 1, {}).unwrapped.core.network.n_masses
    env = make("drop_env/DropShape-v2", n_masses, {})  # the equilibrium (N, 2) has the batch's length
    paths = {".".join(p) for p in member_data(env.unwrapped.core)}
    assert env.unwrapped.core.equilibrium.shape[0] == n_masses
    assert "equilibrium" not in paths and "state.positions" in paths
