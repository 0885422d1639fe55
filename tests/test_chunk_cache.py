"""The sweep cache of :mod:`drop_env.analysis.chunks` trusted on any disk: a damaged chunk
(truncated, empty, a flipped byte, an array or its key missing, a value changed in a valid
file, another chunk's file, a file from before checksums) is named in a warning, set aside
and computed again, giving what a fresh run gives; concurrent writers of one chunk, threads
or processes, never fail and never let a reader see a partial chunk; a full disk stops a
sweep with one line naming the cache folder, keeping the chunks written before it."""
from __future__ import annotations

import errno
import multiprocessing
import os
import re
import warnings
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from drop_env import atomic
from drop_env.analysis import chunks
from drop_env.analysis.chunks import (CHECKSUM_NAME, KEY_NAME, BadChunk, CacheWriteError, Chunk, load_chunk,
                                      run_chunks, save_chunk)

CALLS: list[int] = []  # the seeds _arrays was called with, in this process


def _arrays(seed: int) -> dict:
    """A chunk's result: arrays of several dtypes and shapes, fixed by ``seed``."""
    CALLS.append(seed)
    rng = np.random.default_rng(seed)
    return {"value": rng.normal(size=(4, 5)), "label": rng.integers(-3, 9, size=20),
            "name": np.array([f"cell{seed}-{i}" for i in range(3)]), "scalar": np.array(seed * 0.5)}


SWEEP = [Chunk(f"toy-{s}", _arrays, (s,)) for s in range(4)]
FRESH = [_arrays(s) for s in range(4)]


def _same(results, expected=FRESH):
    assert len(results) == len(expected)
    for r, e in zip(results, expected):
        assert r.keys() == e.keys()
        for name in e:
            np.testing.assert_array_equal(r[name], e[name], strict=True)


def _truncate(p: Path):
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])


def _empty(p: Path):
    p.write_bytes(b"")


def _flip_a_value_byte(p: Path):
    raw = bytearray(p.read_bytes())
    at = raw.find(np.random.default_rng(1).normal(size=(4, 5)).tobytes()) + 17  # inside "value" of seed 1
    assert at > 17
    raw[at] ^= 0x10
    p.write_bytes(bytes(raw))


def _rewrite(p: Path, change):
    with np.load(p) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    np.savez(p, **arrays)


def _drop_array(p: Path):
    _rewrite(p, lambda d: d.pop("label"))


def _drop_key(p: Path):
    _rewrite(p, lambda d: d.pop(KEY_NAME))


def _change_a_value(p: Path):  # a valid npz whose value differs from what was computed
    def change(d):
        d["value"][2, 3] += 1e-12
    _rewrite(p, change)


def _another_chunks_file(p: Path):
    p.write_bytes(p.with_name("toy-2.npz").read_bytes())


def _from_before_checksums(p: Path):
    _rewrite(p, lambda d: [d.pop(KEY_NAME), d.pop(CHECKSUM_NAME)])


DAMAGE = {"truncated": (_truncate, "unreadable"), "empty": (_empty, "unreadable"),
          "flipped byte": (_flip_a_value_byte, "unreadable"),
          "array missing": (_drop_array, "do not match its checksum"),
          "key missing": (_drop_key, f"no {KEY_NAME}"),
          "value changed": (_change_a_value, "do not match its checksum"),
          "another chunk's file": (_another_chunks_file, "holds chunk 'toy-2', not 'toy-1'"),
          "no checksum (older drop_env)": (_from_before_checksums, f"no {KEY_NAME}")}


@pytest.mark.parametrize("kind", DAMAGE)
def test_a_damaged_chunk_is_named_set_aside_and_computed_again(kind, tmp_path):
    damage, why = DAMAGE[kind]
    _same(run_chunks(SWEEP, cache_dir=tmp_path, progress=False))
    path = tmp_path / "toy-1.npz"
    damage(path)
    damaged = path.read_bytes()
    CALLS.clear()
    with pytest.warns(RuntimeWarning) as caught:
        again = run_chunks(SWEEP, cache_dir=tmp_path, progress=False)
    assert len(caught) == 1, [str(w.message) for w in caught]
    (w,) = caught
    message = str(w.message)
    assert "\n" not in message and str(path) in message and why in message, message
    assert "toy-1.npz.bad-1" in message
    _same(again)
    assert CALLS == [1]  # only the bad chunk was computed again
    assert (tmp_path / "toy-1.npz.bad-1").read_bytes() == damaged  # kept as it was, for inspection
    _same([load_chunk(path)], FRESH[1:2])  # the rewritten chunk is whole
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _same(run_chunks(SWEEP, cache_dir=tmp_path, progress=False))  # and is read back quietly
    assert CALLS == [1]


def test_a_chunk_damaged_twice_is_set_aside_twice(tmp_path):
    run_chunks(SWEEP, cache_dir=tmp_path, progress=False)
    for n in (1, 2):
        _empty(tmp_path / "toy-0.npz")
        with pytest.warns(RuntimeWarning, match=re.escape(f"toy-0.npz.bad-{n}")):
            _same(run_chunks(SWEEP, cache_dir=tmp_path, progress=False))
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "toy-0.npz", "toy-0.npz.bad-1", "toy-0.npz.bad-2", "toy-1.npz", "toy-2.npz", "toy-3.npz"]


def test_a_cache_from_before_checksums_is_recomputed_naming_three_chunks_and_counting_the_rest(tmp_path):
    sweep = [Chunk(f"toy-{s}", _arrays, (s,)) for s in range(6)]
    expected = [_arrays(*c.args) for c in sweep]
    for c, result in zip(sweep, expected):
        np.savez(tmp_path / f"{c.key}.npz", **result)  # how chunks were written before
    CALLS.clear()
    with pytest.warns(RuntimeWarning) as caught:
        again = run_chunks(sweep, cache_dir=tmp_path, progress=False)
    messages = [str(w.message) for w in caught]
    assert len(messages) == chunks.NAMED_BAD_CHUNKS + 1 == 4
    for n, m in zip(range(3), messages):
        assert m.startswith(f"cached chunk {tmp_path / f'toy-{n}.npz'} is bad: no {KEY_NAME}")
    assert messages[3] == f"3 more bad chunk(s) in {tmp_path} set aside as KEY.npz.bad-<n> and computed again"
    _same(again, expected)
    assert CALLS == list(range(6))
    assert len(list(tmp_path.glob("*.npz.bad-1"))) == 6


def test_every_flipped_byte_of_an_array_is_caught_and_any_other_is_harmless(tmp_path):
    path = tmp_path / "toy-1.npz"
    save_chunk(path, FRESH[1])
    raw = path.read_bytes()
    with zipfile.ZipFile(path) as z:  # where each .npy member (its header and data) lies in the file
        members = [z.read(info) for info in z.infolist()]
    inside = np.zeros(len(raw), bool)
    for m in members:
        at = raw.find(m)
        assert at > 0 and raw.find(m, at + 1) < 0
        inside[at:at + len(m)] = True
    for at in range(len(raw)):
        bad = bytearray(raw)
        bad[at] ^= 0x01
        path.write_bytes(bytes(bad))
        try:
            back = load_chunk(path)
        except BadChunk as err:
            assert "\n" not in str(err)
        else:  # a zip field nothing reads (a timestamp, a size the central directory repeats)
            assert not inside[at], f"a flip at byte {at} of an array went unnoticed"
            _same([back], FRESH[1:2])


def test_a_changed_key_is_caught_even_with_a_fresh_checksum(tmp_path):
    path = tmp_path / "toy-1.npz"
    save_chunk(path, FRESH[1], "toy-9")
    with pytest.raises(BadChunk, match="holds chunk 'toy-9', not 'toy-1'"):
        load_chunk(path)
    _same([load_chunk(path, "toy-9")], FRESH[1:2])


def test_a_result_the_cache_cannot_hold_is_refused(tmp_path):
    with pytest.raises(TypeError, match=KEY_NAME):
        save_chunk(tmp_path / "k.npz", {KEY_NAME: np.zeros(1)})
    with pytest.raises(TypeError, match="Python objects"):
        save_chunk(tmp_path / "k.npz", {"x": np.array([None, 1])})
    assert list(tmp_path.iterdir()) == []


def _payload(writer: int, j: int) -> dict:
    # large enough (400 kB) that writes overlap
    return {"value": np.full(50_000, writer * 1000.0 + j), "who": np.array([writer, j])}


def _write_and_read(args) -> int:
    """Write one chunk ``n`` times and read it back after each write; every read must be
    some writer's whole chunk. Returns the reads verified."""
    folder, writer, n = args
    path = Path(folder) / "shared.npz"
    for j in range(n):
        save_chunk(path, _payload(writer, j))
        back = load_chunk(path)  # BadChunk (a partial or mixed file) fails the test
        w, k = (int(v) for v in back["who"])
        np.testing.assert_array_equal(back["value"], _payload(w, k)["value"])
    return n


@pytest.mark.parametrize("workers", ["threads", "processes"])
def test_concurrent_writers_of_one_chunk_never_fail_nor_mix(workers, tmp_path):
    jobs = [(str(tmp_path), w, 12) for w in range(8)]
    if workers == "threads":
        with ThreadPoolExecutor(8) as pool:
            reads = list(pool.map(_write_and_read, jobs))
    else:
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        with multiprocessing.get_context(method).Pool(8) as pool:
            reads = pool.map(_write_and_read, jobs, chunksize=1)
    assert reads == [12] * 8
    assert [p.name for p in tmp_path.iterdir()] == ["shared.npz"]  # no temporary file left


def _full_disk_after(n_ok: int):
    """A write_npz that writes ``n_ok`` chunks, then fails part way as a full disk does."""
    real, count = atomic.write_npz, [0]

    def write_npz(path, arrays):
        count[0] += 1
        if count[0] <= n_ok:
            return real(path, arrays)

        def partial(fh):
            fh.write(b"PK\x03\x04 the first bytes of a chunk")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return atomic.write_atomic(path, partial)
    return write_npz


def test_a_full_disk_stops_the_sweep_in_one_line_keeping_the_chunks_written(tmp_path, monkeypatch):
    monkeypatch.setattr(chunks, "write_npz", _full_disk_after(2))
    with pytest.raises(CacheWriteError) as caught:
        run_chunks(SWEEP, cache_dir=tmp_path, progress=False)
    err = caught.value
    assert isinstance(err, OSError) and isinstance(err, ValueError) and err.errno == errno.ENOSPC
    message = str(err)
    assert "\n" not in message
    assert f"cannot write chunk toy-2.npz to the chunk cache {tmp_path}: No space left on device" in message
    assert "2 finished chunk(s) are kept there" in message and "free space there" in message and "--cache" in message
    assert sorted(p.name for p in tmp_path.iterdir()) == ["toy-0.npz", "toy-1.npz"]  # nor a temporary file
    monkeypatch.undo()
    CALLS.clear()
    _same(run_chunks(SWEEP, cache_dir=tmp_path, progress=False))  # the rerun reads the two back
    assert CALLS == [2, 3]


def test_a_full_disk_ends_the_tongues_command_with_one_line(tmp_path, monkeypatch, capsys):
    from drop_env.cli import main

    monkeypatch.setattr(chunks, "write_npz", _full_disk_after(0))
    code = main(["tongues", "--out", str(tmp_path), "--a-range", "4,4", "--f-range", "0.74,0.74",
                 "--duration", "20", "--window", "10", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    *before, last = err.splitlines()  # before: at most numba's note that it compiles a kernel
    assert all(line.startswith("drop_env: compiling") for line in before), err
    assert last.startswith("drop-env tongues: error: cannot write chunk ")
    assert f"to the chunk cache {tmp_path / '.cache'}: No space left on device" in last
    assert list((tmp_path / ".cache").iterdir()) == []


def test_a_damaged_tongue_map_chunk_gives_the_fresh_map(tmp_path):
    from drop_env.analysis.tongues import TongueProtocol, grid_cells, tongue_map, tongue_scene

    scene, protocol = tongue_scene(0.04), TongueProtocol(duration=40.0, window=20.0, chunk=3)
    a, f = grid_cells((4.0, 4.0), 1, (0.70, 0.80), 6)  # two chunks of 3 per start
    fresh = tongue_map(scene, a, f, protocol, cache_dir=tmp_path, progress=False)
    first = sorted(tmp_path.glob("*.npz"))[0]
    _change_a_value_in(first)
    with pytest.warns(RuntimeWarning, match=re.escape(str(first))):
        again = tongue_map(scene, a, f, protocol, cache_dir=tmp_path, progress=False)
    for x, y in ((again.first, fresh.first), (again.second, fresh.second)):
        assert x.keys() == y.keys()
        for k in x:
            np.testing.assert_array_equal(x[k], y[k], strict=True)


def _change_a_value_in(p: Path):
    """Change the first float array's first value in a valid npz."""
    def change(d):
        name = next(k for k, v in d.items() if v.dtype.kind == "f" and v.size)
        d[name].flat[0] += 1.0
    _rewrite(p, change)


def test_a_cache_folder_that_cannot_be_made_is_one_line(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(CacheWriteError, match=re.escape(f"cannot create the chunk cache {tmp_path / 'file' / 'c'}: "
                                                        "Not a directory; ")):
        run_chunks(SWEEP, cache_dir=tmp_path / "file" / "c", progress=False)
