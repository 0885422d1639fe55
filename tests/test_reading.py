"""The ring reading: what the kernel accumulates as it samples is what the numpy
reference computes from the same samples recorded."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from drop_env import NetworkSpec, Scene
from drop_env.envs.config import EnvConfig
from drop_env.kernel import build_kernel
from drop_env.kernel.reading import RingReading
from drop_env.observables import radii

FIXED = replace(EnvConfig().scene, record=("positions", "phase"), record_every=10, dt=0.01)
ADAPTIVE = replace(FIXED, integrator="dopri5", adaptive=True, dt=0.04, rtol=1e-7, atol=1e-9)


def reading_of(kernel, strobes: bool, modes: bool = True) -> RingReading:
    net = kernel.network
    ring = len(net.layers) - 1
    return RingReading(net, ring, radii(np.array(kernel.start_positions))[net.layer_slices[ring]], strobes, modes)


# numba's four compiled paths; the reference backends' one way (the front reduces their
# samples), on torch's fixed steps (its adaptive path takes minutes on a CPU); and a
# reading of strobes only
CASES = [("numba", scene, batch, True) for scene in (FIXED, ADAPTIVE) for batch in (1, 8)] + [
    ("numpy", FIXED, 8, True), ("numpy", ADAPTIVE, 8, True), ("torch", FIXED, 8, True), ("numba", FIXED, 8, False)]


@pytest.mark.parametrize("backend, scene, batch, modes", CASES,
                         ids=[f"{b}-{'adaptive' if s.adaptive else 'fixed'}-{n}{'' if m else '-strobes only'}"
                              for b, s, n, m in CASES])
def test_kernel_sums_are_the_reference_sums_of_its_samples(backend, scene, batch, modes):
    """Three calls in a row, the last of several members blowing up in the second
    (a′ = 5000): every sum a kernel that records nothing returns equals the numpy
    reference's sums of the samples the same backend records, from the state the call
    started in, to round-off; the strobes come one per forcing period."""
    if backend == "torch":
        pytest.importorskip("torch")
    kernel = build_kernel(scene, backend=backend)
    bare = build_kernel(replace(scene, record=()), backend=backend)  # records nothing: only the reading
    reading = reading_of(kernel, strobes=True, modes=modes)
    state = kernel.initial_state(batch, perturbation=0.02, rng=4, positions=np.array(kernel.start_positions))
    a = np.linspace(1.0, 5.0, batch)
    f = np.linspace(0.6, 1.4, batch)
    strobes = 0
    for call in range(3):
        if call == 1 and batch > 1:
            a[-1] = 5000.0
        roll = kernel.advance(state, 100, a, f)
        want = reading.of_samples(roll.record["positions"], roll.record["phase"], state.positions, state.phase)
        roll = bare.advance(state, 100, a, f, reading=reading)
        assert set(roll.reading) == set(want)
        room = roll.reading["strobes"].shape[1]  # the most the call can bring
        assert np.all(want["n_strobes"] <= room) and not want["strobes"][:, room:].any()
        want["strobes"] = want["strobes"][:, :room]
        for name, value in want.items():
            assert roll.reading[name].flags.c_contiguous, name
            np.testing.assert_allclose(roll.reading[name], value, rtol=1e-11, atol=1e-13, err_msg=name)
        strobes += roll.reading["n_strobes"]
        state = roll.state
    kept = slice(None, -1) if batch > 1 else slice(None)
    assert state.alive[kept].all() and (batch == 1 or not state.alive[-1])
    periods = f[kept] * 3 * 100 * scene.dt
    assert np.all(np.abs(strobes[kept] - periods) <= 1) and np.all(strobes[kept] > 0)


def test_a_reading_without_strobes_has_none():
    kernel = build_kernel(replace(FIXED, record=()), backend="numba")
    state = kernel.initial_state(2, perturbation=0.02, rng=1, positions=np.array(kernel.start_positions))
    sums = kernel.advance(state, 100, 3.0, 1.0, reading=reading_of(kernel, strobes=False)).reading
    assert sums["strobes"].shape == (2, 0, 0) and sums["dev_sum"].shape == (2, 0)
    assert np.all(sums["power"] > 0) and np.all(sums["turned"] > 0)


def test_bad_readings_are_refused():
    kernel = build_kernel(replace(FIXED, record=()), backend="numpy")
    state = kernel.initial_state(1)
    with pytest.raises(ValueError, match="^reading must be a drop_env.kernel.reading.RingReading, not dict$"):
        kernel.advance(state, 10, 1.0, 1.0, reading={})
    other = build_kernel(Scene(network=NetworkSpec(layers=(1, 8))), backend="numpy").network
    with pytest.raises(ValueError, match="^reading was made for another network"):
        kernel.advance(state, 10, 1.0, 1.0, reading=RingReading(other, 1, radii(other.positions)[other.layer_slices[1]]))
    with pytest.raises(ValueError, match="^n_steps=15 is not a multiple of record_every=10"):
        kernel.advance(state, 15, 1.0, 1.0, reading=reading_of(kernel, False))
    with pytest.raises(ValueError, match=r"^ring=0 is not a ring of layers="):
        RingReading(kernel.network, 0, [1.0])
