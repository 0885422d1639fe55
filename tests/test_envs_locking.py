"""The stroboscopic buffer and the locking score on signals whose period is known exactly."""
from __future__ import annotations

import numpy as np
import pytest

from drop_env import Network, NetworkSpec
from drop_env.envs.config import EnvConfig
from drop_env.envs.locking_task import LockingTask, _prime_factors
from drop_env.envs.strobe import StrobeBuffer

F = 1.3  # forcing frequency of the synthetic signals
H = 0.01  # time between samples


def test_strobes_of_a_linear_signal_are_exact():
    """x(t) = t is linear, so interpolating across the phase wrap is exact: the k-th
    strobe is k / f. Fed in chunks, and more strobes than the capacity, oldest dropped."""
    buf = StrobeBuffer(batch=2, capacity=5, width=1)
    buf.reset(np.arange(2), np.zeros(2), np.zeros((2, 1)))
    t = H * np.arange(1, 1001)  # 10 time units: 13 forcing periods
    phases = np.mod(2 * np.pi * F * t, 2 * np.pi)
    for chunk in np.array_split(np.arange(1000), 7):
        buf.push(np.tile(phases[chunk], (2, 1)), np.tile(t[chunk, None], (2, 1, 1)))
    values, valid = buf.chronological()
    assert buf.count.tolist() == [13, 13] and valid.all()
    np.testing.assert_allclose(values[:, :, 0], np.tile(np.arange(9, 14) / F, (2, 1)), rtol=0, atol=1e-12)


def test_prime_factors():
    assert [_prime_factors(q) for q in (1, 2, 4, 6, 8, 12, 9)] == [[], [2], [2], [2, 3], [2], [2, 3], [3]]


def synthetic_run(q: int, target: int, periods: int = 30, steps: int = 40):
    """A ring of 8 masses whose radii repeat every q forcing periods: r_i(t) = 1 +
    0.05 cos(2π f t / q + 2π i / 8), fed to the locking task in ``steps`` intervals."""
    net = Network.from_spec(NetworkSpec(layers=(1, 8)))
    run = LockingTask(target_ratio=target).bind(net, net.positions, EnvConfig(layers=(1, 8)))
    t = H * np.arange(1, round(periods / F / H) + 1)
    theta = 2 * np.pi * np.arange(8) / 8
    r = 1.0 + 0.05 * np.cos(2 * np.pi * F * t[:, None] / q + theta)
    pos = np.zeros((1, len(t), 9, 2))
    pos[0, :, 1:, 0], pos[0, :, 1:, 1] = r * np.cos(theta), r * np.sin(theta)
    phases = np.mod(2 * np.pi * F * t, 2 * np.pi)[None]

    class Start:  # the state the run starts from: phase 0, radii of t = 0
        phase = np.zeros(1)
        positions = np.zeros((1, 9, 2))
    Start.positions[0, 1:] = (1.0 + 0.05 * np.cos(theta))[:, None] * np.stack([np.cos(theta), np.sin(theta)], -1)
    run.reset(1, np.array([0]), Start)
    for idx in np.array_split(np.arange(len(t)), steps):
        score, info = run.evaluate(pos[:, idx], phases[:, idx], np.array([F * H * len(idx)]))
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

    class Start:
        phase = np.zeros(1)
        positions = net.positions[None].copy()
    run.reset(1, np.array([0]), Start)
    t = H * np.arange(1, 2001)
    pos = np.broadcast_to(net.positions, (1, len(t), 9, 2))
    score, info = run.evaluate(pos, np.mod(2 * np.pi * F * t, 2 * np.pi)[None], np.array([F * 20.0]))
    assert info["strobes"][0] == 16 and info["oscillation"][0] == 0.0 and score[0] == 0.0
