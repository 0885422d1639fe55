"""Scene and Stability take numbers of any numeric type (numpy scalars included) and
refuse anything else with a ValueError that names the value and the fix, never a numpy
or math TypeError; a flag must be a flag."""
from __future__ import annotations

import numpy as np
import pytest

from drop_env import Scene, Stability, build_kernel


@pytest.mark.parametrize("kwargs", [
    dict(dt=np.float32(1e-3)), dict(dt=np.float64(1e-3)), dict(b=np.float32(0.5)), dict(b=np.int64(1)),
    dict(rtol=np.float32(1e-6), atol=np.float64(1e-9)), dict(record=("energy",), record_every=np.int64(10)),
    dict(forcing=np.bool_(False)), dict(integrator="dopri5", adaptive=np.bool_(True)),
])
def test_numpy_scalars_are_numbers(kwargs):
    # Each is stored as the plain Python number it stands for, so a kernel built from the
    # scene runs (and a state made with it has dt == scene.dt).
    sc = Scene(**kwargs)
    for name, value in kwargs.items():
        stored = getattr(sc, name)
        if isinstance(value, (str, tuple)):
            continue
        assert type(stored) in (float, int, bool) and stored == value, (name, stored)
    k = build_kernel(sc, backend="numpy")
    k.advance(k.initial_state(1), 10 if "record_every" in kwargs else 2, 1.0, 1.0)


def test_stability_takes_numpy_scalars():
    st = Stability(min_stretch=np.float32(0.1), max_energy_growth=np.int64(100), detect_folding=np.bool_(False))
    assert (st.min_stretch, st.max_energy_growth, st.detect_folding) == (pytest.approx(0.1), 100.0, False)
    assert type(st.min_stretch) is float and type(st.detect_folding) is bool


@pytest.mark.parametrize("kwargs, match", [
    (dict(forcing="no"), r"forcing='no' .*True or False"),
    (dict(forcing=0), r"forcing=0 .*True or False"),
    (dict(dt="0.001"), r"dt='0\.001' .*number"),
    (dict(rtol=[1e-6]), r"rtol=\[1e-06\] .*number"),
    (dict(record_every=np.float64(2)), r"record_every=2\.0 .*integer"),
    (dict(dt=np.float32(0.5)), r"dt=0\.5 must lie in \(0, 0\.1\]"),
])
def test_a_scene_refuses_what_is_not_its_type(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Scene(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(min_stretch="0.1"), r"min_stretch='0\.1' .*number"),
    (dict(max_energy_growth=None), r"max_energy_growth=None .*number"),
    (dict(min_stretch=True), r"min_stretch=True .*number"),
    (dict(detect_folding="off"), r"detect_folding='off' .*True or False"),
    (dict(min_stretch=np.float64(1.5)), r"min_stretch=1\.5 must lie in \(0, 1\)"),
])
def test_stability_refuses_what_is_not_its_type(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Stability(**kwargs)
