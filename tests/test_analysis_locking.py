"""The locking classifier and its parts on synthetic signals whose ratio is known exactly:
pure sub-harmonics, a p/q lock, a golden-ratio pair, a chaotic forced oscillator, noise."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from drop_env.analysis.locking import LockingParams, classify_locking, stroboscopic
from drop_env.analysis.return_map import return_map, successive_maxima
from drop_env.analysis.spectra import dominant_frequency, line_fraction, peaks, spectrum

FP = 1.3  # forcing frequency of the synthetic signals
DT = 0.01
T = np.arange(0.0, 300.0, DT)
GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def _sub(q: int) -> np.ndarray:
    """A forced line at f_p plus a stronger sub-harmonic at f_p/q."""
    return 0.4 * np.sin(2 * np.pi * FP * T) + np.sin(2 * np.pi * FP / q * T + 0.3)


@pytest.mark.parametrize("q, kind", [(1, "1"), (2, "1/2"), (4, "1/4"), (8, "1/8")])
def test_subharmonics_are_locked_at_1_over_q(q, kind):
    lk = classify_locking(_sub(q), DT, FP)
    assert lk.kind == kind
    assert (lk.p, lk.q) == (1, q)
    assert lk.f_n == pytest.approx(FP / q)
    assert lk.confidence > 0.9


def test_other_rational_lock_is_p_over_q():
    x = 0.3 * np.sin(2 * np.pi * FP * T) + np.sin(2 * np.pi * FP * 2 / 5 * T + 0.3)
    lk = classify_locking(x, DT, FP)
    assert (lk.kind, lk.name, lk.label) == ("p/q", "2/5", 5)


def test_golden_pair_is_quasi_periodic_with_a_closed_return_map():
    x = np.cos(2 * np.pi * FP * GOLDEN * T) + 0.3 * np.cos(2 * np.pi * FP * T)
    lk = classify_locking(x, DT, FP)
    assert lk.kind == "quasi-periodic" and lk.label == 4
    assert lk.loop.closed
    # the reported ratio is the dominant line, golden to a small fraction of a bin
    assert lk.ratio == pytest.approx(GOLDEN, abs=0.05 / 300 / FP)
    assert np.all(np.nan_to_num(lk.strobe_error, nan=1.0) >= LockingParams().strobe_tol)


def test_weak_slow_modulation_is_judged_by_the_modulation():
    # the paper's quasi-periodic case: f_n ≈ f_p/11.6 riding on the forced oscillation;
    # 11.6 is 11 within 5% of the carrier's size, yet must not be called 11/11
    x = (1.0 + 0.2 * np.cos(2 * np.pi * FP / 11.6 * T)) * np.cos(2 * np.pi * FP * T)
    assert classify_locking(x, DT, FP).kind == "quasi-periodic"


def test_chaotic_forced_oscillator_is_aperiodic():
    # Ueda's oscillator x'' + 0.05 x' + x^3 = 7.5 cos t, chaotic at these values
    sol = solve_ivp(lambda t, y: [y[1], -0.05 * y[1] - y[0] ** 3 + 7.5 * np.cos(t)], (0, 1000), [1.0, 0.0],
                    t_eval=np.arange(0, 1000, 0.05), rtol=1e-8, atol=1e-8)
    lk = classify_locking(sol.y[0], 0.05, 1 / (2 * np.pi), transient=100.0)
    assert lk.kind == "aperiodic" and lk.label == 0
    assert not lk.loop.closed


def test_white_noise_is_aperiodic_without_lines():
    x = np.random.default_rng(1).normal(size=T.size)
    lk = classify_locking(x, DT, FP)
    assert lk.kind == "aperiodic"
    assert lk.line_fraction < 0.5
    assert np.nanmin(lk.strobe_error) > 0.5  # unrelated samples: mismatch near 1


def test_flat_signal_has_no_oscillation():
    lk = classify_locking(np.full(T.size, 3.0), DT, FP)
    assert (lk.kind, lk.label) == ("none", 0)


def test_transient_is_discarded():
    # a decaying free oscillation on top of a period-2 response: locked only after it
    x = np.sin(np.pi * FP * T) + 2.0 * np.exp(-T / 5.0) * np.sin(2 * np.pi * 0.37 * T)
    assert classify_locking(x, DT, FP).kind != "1/2"
    assert classify_locking(x, DT, FP, transient=100.0).kind == "1/2"


def test_logistic_map_draws_an_open_arch_not_a_loop():
    s = [0.3]
    for _ in range(400):
        s.append(4.0 * s[-1] * (1.0 - s[-1]))
    signal = np.concatenate([[0.0, v, 0.0] for v in s])  # each value a local maximum
    rm = return_map(signal)
    assert rm.n_points == len(s) - 1
    assert not rm.closed and rm.angular_gap > np.pi / 3
    np.testing.assert_allclose(rm.current, 4 * rm.previous * (1 - rm.previous), atol=1e-12)


def test_successive_maxima_are_refined_between_samples():
    t = np.arange(0, 20, 0.1)
    m = successive_maxima(np.cos(2 * np.pi * 0.33 * t))
    np.testing.assert_allclose(m, 1.0, atol=2e-3)


def test_spectral_peak_is_refined_below_the_bin_width():
    f0 = 0.4321
    x = np.sin(2 * np.pi * f0 * T)
    spec = spectrum(x, DT)
    assert abs(dominant_frequency(x, DT) - f0) < 0.02 * spec.resolution
    (f, h), = peaks(spec, count=1)
    assert h == pytest.approx(1.0, abs=0.04)  # a unit sine: unit peak, to the Gaussian fit's few per cent
    assert line_fraction(spec) > 0.99


def test_stroboscopic_samples_of_a_period_one_signal_are_constant():
    s = stroboscopic(np.sin(2 * np.pi * FP * T) + 2.0, DT, FP)
    assert s.size == int(300 * FP) or s.size == int(300 * FP) + 1
    np.testing.assert_allclose(s, 2.0, atol=1e-3)


@pytest.mark.parametrize("bad", [dict(max_q=0), dict(strobe_tol=1.5), dict(min_line_fraction=0.0)])
def test_bad_parameters_name_the_value(bad):
    with pytest.raises(ValueError, match=list(bad)[0]):
        LockingParams(**bad)


def test_bad_input_names_the_fix():
    with pytest.raises(ValueError, match="f_p"):
        classify_locking(_sub(2), DT, 0.0)
    with pytest.raises(ValueError, match="transient"):
        classify_locking(_sub(2), DT, FP, transient=400.0)


def test_a_subharmonic_crossing_zero_at_every_strobe_is_not_period_one():
    # sin(π f_p t) is 0 at every t = k/f_p: a one-phase stroboscope would call it period 1
    assert classify_locking(np.sin(np.pi * FP * T), DT, FP).kind == "1/2"
