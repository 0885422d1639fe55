"""agents/evaluation/stats.py on samples whose answer is known exactly."""
from __future__ import annotations

import numpy as np
import pytest

from agents.evaluation import stats


def test_iqm_of_a_known_array():
    assert stats.iqm([1, 2, 3, 4, 5, 6, 7, 100]) == 4.5  # 3, 4, 5, 6 remain
    assert stats.iqm([[8, 1], [7, 2], [3, 6], [5, 4]]) == 4.5
    assert stats.iqm(np.array([[1, 2, 3, 4], [10, 20, 30, 40]]), axis=-1).tolist() == [2.5, 25.0]


def test_interval_of_a_constant_sample_is_the_constant():
    r = stats.interval(np.full((3, 4), 7.0), "mean")
    assert (r["value"], r["lo"], r["hi"]) == (7.0, 7.0, 7.0)


def test_interval_contains_the_true_mean_in_a_seeded_case():
    x = np.random.default_rng(0).normal(3.0, 1.0, (5, 40))
    for statistic in ("mean", "iqm"):  # a normal's IQM is its mean
        r = stats.interval(x, statistic, seed=1)
        assert r["lo"] < 3.0 < r["hi"], r
        assert r["hi"] - r["lo"] < 0.6  # 200 samples of sd 1: a narrow interval, far from 0
        assert r["lo"] <= r["value"] <= r["hi"]


def test_hierarchical_draws_seeds_stratified_keeps_them():
    # two seeds whose episodes all agree: within-seed resampling cannot move the mean
    x = np.array([[0.0, 0.0, 0.0], [10.0, 10.0, 10.0]])
    s = stats.interval(x, "mean", scheme="stratified")
    assert (s["lo"], s["hi"]) == (5.0, 5.0)
    h = stats.interval(x, "mean", scheme="hierarchical")
    assert h["lo"] == 0.0 and h["hi"] == 10.0  # both seeds drawn twice happen in 2000 replicates


def test_probability_of_improvement_known_values():
    y = np.random.default_rng(0).normal(0, 1, (2, 10))
    dominated = stats.probability_of_improvement(y + 100, y)
    assert (dominated["value"], dominated["lo"], dominated["hi"]) == (1.0, 1.0, 1.0)
    assert stats.probability_of_improvement(y - 100, y)["value"] == 0.0
    assert stats.probability_of_improvement(y, y)["value"] == 0.5  # identical samples
    assert stats.probability_of_improvement([[1.0, 2.0, 3.0]], [[2.0]])["value"] == 0.5  # 1/3 + ½·1/3
    assert stats.probability_of_improvement([[3.0, 4.0]], [[1.0, 2.0, 3.0]])["value"] == pytest.approx(5.5 / 6)


def test_mean_difference_paired_and_verdicts():
    y = np.random.default_rng(2).normal(0, 5, (3, 8))
    d = stats.mean_difference(y + 2.0, y)  # paired: the episodes' spread cancels exactly
    assert d["paired"] and d["value"] == pytest.approx(2.0)
    assert d["lo"] == pytest.approx(2.0) and d["hi"] == pytest.approx(2.0)
    assert stats.verdict(d) == "beats"
    assert stats.verdict(stats.mean_difference(y - 2.0, y)) == "is beaten by"
    # the same distribution, independently drawn: the interval holds 0
    rng = np.random.default_rng(3)
    c = stats.compare(rng.normal(0, 1, (5, 20)), rng.normal(0, 1, (5, 20)))
    assert c["mean_difference"]["lo"] < 0 < c["mean_difference"]["hi"]
    assert c["verdict"] == "does not differ from"
    assert c["probability_of_improvement"]["lo"] < 0.5 < c["probability_of_improvement"]["hi"]
    unpaired = stats.mean_difference(np.ones((2, 3)), np.zeros((2, 4)))
    assert not unpaired["paired"] and (unpaired["lo"], unpaired["hi"]) == (1.0, 1.0)


def test_bad_input_names_the_fix():
    with pytest.raises(ValueError, match="non-finite"):
        stats.interval([[1.0, np.nan]])
    with pytest.raises(ValueError, match="scheme='seeds' is not one of"):
        stats.interval([[1.0]], scheme="seeds")
    with pytest.raises(ValueError, match="reps=0 must be an integer >= 1"):
        stats.interval([[1.0]], reps=0)
    with pytest.raises(ValueError, match="statistic='median'"):
        stats.interval([[1.0]], "median")
    with pytest.raises(ValueError, match="paired=True needs scores of one shape"):
        stats.mean_difference(np.ones((2, 3)), np.ones((2, 4)), paired=True)
