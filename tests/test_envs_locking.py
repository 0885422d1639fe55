"""The stroboscopic buffer and the locking score on signals whose period is known exactly."""
from __future__ import annotations

import numpy as np
import pytest

from drop_env import Network, NetworkSpec
from drop_env.envs.config import EnvConfig
from drop_env.envs.locking_task import LockingTask, _prime_factors
from drop_env.envs.strobe import StrobeBuffer
from drop_env.kernel.reading import RingReading

F = 1.3  # forcing frequency of the synthetic signals
H = 0.01  # time between samples


def ring_positions(r: np.ndarray) -> np.ndarray:
    """Positions (1, T, 9, 2) of a centre mass and a ring of 8 at radii ``r`` (T, 8)."""
    theta = 2 * np.pi * np.arange(8) / 8
    pos = np.zeros((1, len(r), 9, 2))
    pos[0, :, 1:, 0], pos[0, :, 1:, 1] = r * np.cos(theta), r * np.sin(theta)
    return pos


def test_strobes_of_a_linear_signal_are_exact():
    """r(t) = 1 + t is linear, so interpolating across the phase wrap is exact: the k-th
    strobe is 1 + k / f. Fed in chunks, each after the last sample of the one before, and
    more strobes than the buffer's capacity, oldest dropped."""
    net = Network.from_spec(NetworkSpec(layers=(1, 8)))
    reading = RingReading(net, 1, np.ones(8), strobes=True)
    buf = StrobeBuffer(batch=1, capacity=5, width=8)
    buf.reset(np.arange(1))
    t = H * np.arange(0, 1001)  # 10 time units: 13 forcing periods
    pos = ring_positions(np.repeat(1.0 + t[:, None], 8, axis=1))
    phases = np.mod(2 * np.pi * F * t, 2 * np.pi)[None]
    for chunk in np.array_split(np.arange(1, 1001), 7):
        prev = chunk[0] - 1
        sums = reading.of_samples(pos[:, chunk], phases[:, chunk], pos[:, prev], phases[:, prev])
        np.testing.assert_allclose(sums["dev_sum"][0], np.sum(t[chunk]), rtol=1e-12)
        buf.push(sums["strobes"], sums["n_strobes"])
    values, valid = buf.chronological()
    assert buf.count.tolist() == [13] and valid.all()
    np.testing.assert_allclose(values[0], np.repeat(1.0 + np.arange(9, 14)[:, None] / F, 8, axis=1), rtol=0,
                               atol=1e-12)


def test_prime_factors():
    assert [_prime_factors(q) for q in (1, 2, 4, 6, 8, 12, 9)] == [[], [2], [2], [2, 3], [2], [2, 3], [3]]


def synthetic_run(q: int, target: int, periods: int = 30, steps: int = 40):
    """A ring of 8 masses whose radii repeat every q forcing periods: r_i(t) = 1 +
    0.05 cos(2π f t / q + 2π i / 8), fed to the locking task in ``steps`` intervals."""
    net = Network.from_spec(NetworkSpec(layers=(1, 8)))
    run = LockingTask(target_ratio=target).bind(net, net.positions, EnvConfig(layers=(1, 8)))
    t = H * np.arange(0, round(periods / F / H) + 1)
    theta = 2 * np.pi * np.arange(8) / 8
    pos = ring_positions(1.0 + 0.05 * np.cos(2 * np.pi * F * t[:, None] / q + theta))
    phases = np.mod(2 * np.pi * F * t, 2 * np.pi)[None]
    run.reset(1, np.array([0]), None)
    for idx in np.array_split(np.arange(1, len(t)), steps):
        sums = run.reading.of_samples(pos[:, idx], phases[:, idx], pos[:, idx[0] - 1], phases[:, idx[0] - 1])
        score, info = run.evaluate(sums, len(idx), np.array([F * H * len(idx)]))
    return run, score[0], info


@pytest.mark.parametrize("q", [1, 2, 4, 8])
def test_a_period_q_response_scores_only_at_q(q):
    run, score, info = synthetic_run(q, target=q)
    assert info["measured_ratio"][0] == q
    s2 = info["oscillation"][0] ** 2
    gate = s2 / (s2 + 0.01**2)  # response_floor = 0.01: strobes match, so only the gate is left
    assert score == pytest.approx(gate, rel=1e-5) and gate > 0.9
    others = [s for r, s in zip(run.ratios, info["lock_scores"][0]) if r != q]
    assert max(others) < 0.05


def test_a_period_two_response_is_not_period_four():
    """Period 2 repeats at lag 4 too; the divisor factor (1 − m_2) removes it."""
    _, score, info = synthetic_run(2, target=4)
    assert score < 1e-3 and info["measured_ratio"][0] == 2


def test_a_still_ring_is_not_locked():
    """No oscillation: strobes agree trivially, but the response gate gives 0."""
    net = Network.from_spec(NetworkSpec(layers=(1, 8)))
    run = LockingTask(target_ratio=1).bind(net, net.positions, EnvConfig(layers=(1, 8)))
    run.reset(1, np.array([0]), None)
    t = H * np.arange(1, 2001)
    pos = np.broadcast_to(net.positions, (1, len(t), 9, 2))
    sums = run.reading.of_samples(pos, np.mod(2 * np.pi * F * t, 2 * np.pi)[None], net.positions[None], np.zeros(1))
    score, info = run.evaluate(sums, len(t), np.array([F * 20.0]))
    assert info["strobes"][0] == 16 and info["oscillation"][0] == 0.0 and score[0] == 0.0
