"""drop_env.atomic: a path is replaced by the whole new file or left as it was, and no
temporary file outlives a failed write."""
from __future__ import annotations

import csv
import errno
import os

import numpy as np
import pytest

from drop_env import atomic


def test_bytes_text_npz_and_a_writer_callback(tmp_path):
    assert atomic.write_bytes(tmp_path / "b.bin", b"\x00\x01") == tmp_path / "b.bin"
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    atomic.write_text(tmp_path / "t.txt", "é\n", encoding="latin-1")
    assert (tmp_path / "t.txt").read_bytes() == b"\xe9\n"
    atomic.write_npz(tmp_path / "a.npz", {"x": np.arange(3)})
    with np.load(tmp_path / "a.npz") as z:
        np.testing.assert_array_equal(z["x"], [0, 1, 2])
    atomic.write_atomic(tmp_path / "r.csv", lambda fh: csv.writer(fh).writerows([[1, 2]]), text=True, newline="")
    assert (tmp_path / "r.csv").read_bytes() == b"1,2\r\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npz", "b.bin", "r.csv", "t.txt"]


def test_a_new_file_has_the_permissions_of_an_ordinary_one(tmp_path):
    old = os.umask(0o027)
    try:
        atomic.write_text(tmp_path / "t.txt", "x")
    finally:
        os.umask(old)
    assert (tmp_path / "t.txt").stat().st_mode & 0o777 == 0o640


@pytest.mark.parametrize("error", [OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)), KeyboardInterrupt()])
def test_a_failed_write_leaves_the_old_file_and_no_temporary_one(tmp_path, error):
    path = atomic.write_text(tmp_path / "t.txt", "old")

    def fails(fh):
        fh.write("a part of the new")
        raise error
    with pytest.raises(type(error)):
        atomic.write_atomic(path, fails, text=True)
    assert path.read_text() == "old"
    assert list(tmp_path.iterdir()) == [path]
