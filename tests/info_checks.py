"""Bitwise comparison of observations and vector-env infos, shared by the env tests."""
from __future__ import annotations

import numpy as np


def flat(obs) -> bytes:
    """An observation's bytes (a dict's in key order)."""
    if isinstance(obs, dict):
        return b"".join(np.asarray(obs[k]).tobytes() for k in sorted(obs))
    return np.asarray(obs).tobytes()


def assert_same_info(ours: dict, theirs: dict, where):
    """Every key, mask and value alike (values bitwise; object arrays element by element)."""
    assert sorted(ours) == sorted(theirs), where
    for k, v in theirs.items():
        if isinstance(v, dict):
            assert_same_info(ours[k], v, (where, k))
        elif v.dtype == object:
            for i, (x, y) in enumerate(zip(ours[k], v)):
                assert flat(x) == flat(y) if isinstance(y, (np.ndarray, dict)) else x == y, (where, k, i)
        else:
            assert ours[k].dtype == v.dtype and ours[k].tobytes() == v.tobytes(), (where, k)
