"""Copy the exact state of members of a drop core into members of another of the same
configuration, and back: what a planner clones its candidates from.

A member's state is everything a step of it reads and writes: the State's arrays
(positions, velocities, phase, substep counts, status, energy reference, step size, cost),
the core's a′, f′, elapsed steps, start shapes and RNGs, the task's per-member state (its
strobe buffers, running means, targets, holds, goal schedules, the kept interval
measures) and the dynamics' (damping, stiffness, impulse schedules and their generators).
None of it is listed here: the core is walked, as are the objects it holds (the State,
the bound task and what that holds, a StrobeBuffer or a bound sub-task, the dynamics),
and every ndarray whose first axis is the batch and every list of length batch (RNGs,
Generators) is per-member data. So a field a task gains later is copied without a change
here. Everything else (the network, the kernel, the held pool, the scene, the task's
settings) is configuration: a snapshot carries the configuration's identity, the env's
EnvConfig and task settings, and is restored only into a core that has the same.

An array of the configuration whose length happens to equal the batch (the 49 masses'
equilibrium in a vector env of 49 members) is told from per-member data by a probe: a
core of the same configuration with another batch size, where per-member data changes
its length and configuration does not.
"""
from __future__ import annotations

import copy
import dataclasses
import weakref
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

Path = tuple[str, ...]

_probe_lengths: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()  # core -> {path: length} of its probe


@dataclass(frozen=True, eq=False)
class Snapshot:
    """The per-member data of ``members`` members of a core, copied, with the identity of
    the configuration it came from (``config``: the EnvConfig, ``task``: the task's
    settings). ``arrays`` maps each per-member array's path (attribute names from the
    core) to a read-only array of the members' rows (members, ...); ``objects`` each
    per-member list's path to the members' entries (RNGs, Generators), which a restore
    deep-copies, so one snapshot can be restored any number of times."""

    config: object
    task: object
    members: int
    arrays: Mapping[Path, np.ndarray]
    objects: Mapping[Path, tuple]

    @property
    def nbytes(self) -> int:
        """The bytes of its arrays (the RNGs' few hundred bytes each not counted)."""
        return sum(a.nbytes for a in self.arrays.values())


def _is_configuration(value) -> bool:
    """Objects the walk does not enter: settings (frozen dataclasses) and the parts built
    from them once (network, kernel, held pool), identical across a configuration."""
    from ..kernel.front import Kernel
    from ..network.network import Network
    from .starts import HeldPool

    if isinstance(value, (Network, Kernel, HeldPool)):
        return True
    return dataclasses.is_dataclass(value) and type(value).__dataclass_params__.frozen


def _entered(value) -> bool:
    return (hasattr(value, "__dict__") and not isinstance(value, type)
            and type(value).__module__.startswith("drop_env.") and not _is_configuration(value))


def leaves(core) -> dict[Path, object]:
    """Every array and list the walk from ``core`` reaches, by path."""
    out: dict[Path, object] = {}
    seen = {id(core)}

    def walk(obj, path: Path) -> None:
        for name, value in vars(obj).items():
            p = path + (name,)
            if isinstance(value, (np.ndarray, list)):
                out[p] = value
            elif _entered(value) and id(value) not in seen:
                seen.add(id(value))
                walk(value, p)

    walk(core, ())
    return out


def _length(value) -> int | None:
    """A leaf's first-axis length (None: a 0-d array has none)."""
    return len(value) if isinstance(value, list) or value.ndim else None


def _probe(core) -> dict[Path, int]:
    """The lengths of the leaves of a core of ``core``'s configuration with another batch."""
    lengths = _probe_lengths.get(core)
    if lengths is None:
        probe = type(core)(core.config, core.task_spec, 2 if core.batch == 1 else 1)
        lengths = {p: _length(v) for p, v in leaves(probe).items()}
        probe.close()
        _probe_lengths[core] = lengths
    return lengths


def member_data(core) -> dict[Path, object]:
    """The per-member arrays and lists of ``core``, by path: first axis (length) the batch,
    where a core of the same configuration with another batch has another length."""
    probe = _probe(core)
    return {p: v for p, v in leaves(core).items() if _length(v) == core.batch and probe.get(p) != core.batch}


def _members(core, index) -> np.ndarray:
    """Member indices (an int, a sequence, a slice or a boolean mask) as an int64 array."""
    try:
        out = np.atleast_1d(np.arange(core.batch)[index])
    except IndexError:
        raise IndexError(f"members {index!r} are not all among the {core.batch} members (0 to {core.batch - 1})") \
            from None
    return out


def _copy(value):
    """A deep copy; of a numpy Generator, its bit generator's state in a fresh one (a
    third of deepcopy's time: a planner restores hundreds per decision)."""
    if type(value) is np.random.Generator:
        bits = value.bit_generator
        fresh = type(bits)()
        fresh.state = bits.state
        return np.random.Generator(fresh)
    return copy.deepcopy(value)


def snapshot(core, index) -> Snapshot:
    """Copies of the per-member data of members ``index`` of ``core``."""
    core.check_open()
    rows = _members(core, index)
    arrays, objects = {}, {}
    for path, value in member_data(core).items():
        if isinstance(value, list):
            objects[path] = tuple(_copy(value[i]) for i in rows)
        else:
            kept = value[rows].copy()
            kept.flags.writeable = False
            arrays[path] = kept
    return Snapshot(core.config, core.task_spec, len(rows), MappingProxyType(arrays), MappingProxyType(objects))


def _differences(a, b) -> tuple[list[str], list[str]]:
    """The fields in which two settings (dataclasses of one type) differ, as name=value."""
    if type(a) is not type(b):
        return [type(a).__name__], [type(b).__name__]
    names = [f.name for f in dataclasses.fields(a) if getattr(a, f.name) != getattr(b, f.name)]
    return [f"{n}={getattr(a, n)!r}" for n in names], [f"{n}={getattr(b, n)!r}" for n in names]


def check_identity(core, snap: Snapshot) -> None:
    if snap.config == core.config and snap.task == core.task_spec:
        return
    mine, theirs = [], []
    for a, b in ((snap.task, core.task_spec), (snap.config, core.config)):
        if a != b:
            d = _differences(a, b)
            mine += d[0]
            theirs += d[1]
    raise ValueError(f"the snapshot was taken from an env with {', '.join(mine)}, this env has {', '.join(theirs)}; "
                     "restore it into an env made with the same id and keyword arguments")


def restore(core, snap: Snapshot, index, source=None) -> None:
    """Members ``index`` of ``core`` become copies of the snapshot's members ``source``
    (one per member of ``index``; default: the snapshot's members in order, or its one
    member into every member of ``index``)."""
    core.check_open()
    if not isinstance(snap, Snapshot):
        raise TypeError(f"restore takes a Snapshot (from env.snapshot(...)), not {type(snap).__name__}")
    check_identity(core, snap)
    rows = _members(core, index)
    if source is None:
        if snap.members not in (1, len(rows)):
            raise ValueError(f"the snapshot holds {snap.members} members and {len(rows)} are to be restored; give "
                             "as many members as it holds, or source= (which snapshot member each gets)")
        source = np.zeros(len(rows), np.int64) if snap.members == 1 else np.arange(len(rows))
    source = np.atleast_1d(np.asarray(source))
    if source.shape != rows.shape or source.dtype.kind not in "iu" or source.min() < 0 \
            or source.max() >= snap.members:
        raise ValueError(f"source={source.tolist()} must name one of the snapshot's {snap.members} members "
                         f"(0 to {snap.members - 1}) for each of the {len(rows)} members restored")
    data = member_data(core)
    if set(data) != set(snap.arrays) | set(snap.objects):
        missing = sorted(".".join(p) for p in set(data) ^ (set(snap.arrays) | set(snap.objects)))
        raise ValueError(f"the snapshot and this env differ in their per-member data ({missing}); restore it "
                         "into an env made with the same id, keyword arguments and drop_env version")
    for path, kept in snap.arrays.items():
        data[path][rows] = kept[source]
    for path, kept in snap.objects.items():
        target = data[path]
        for i, s in zip(rows, source):
            target[i] = _copy(kept[s])
