"""agents/evaluation/time_to_target.py on hand-made traces: what "holds" means, segments at switches,
quantiles with targets never reached."""
from __future__ import annotations

import math

import numpy as np
import pytest

from agents.evaluation import time_to_target as ttt

SCORES = [0.1, 0.6, 0.4, 0.6, 0.7, 0.2]


def _trace(scores, switch_at=(), goal=-1):
    n = len(scores)
    switched = np.zeros((1, n), bool)
    switched[0, list(switch_at)] = True
    return {"score": np.array([scores], float), "time": np.arange(1, n + 1, dtype=float)[None] * 0.5,
            "switched": switched, "goal": np.full((1, n), goal)}


def test_holds_means_at_threshold_for_hold_consecutive_steps():
    # steps 3 and 4 are the first two in a row >= 0.5: the end of step 3 is t = 2.0
    (seg,) = ttt.segments(_trace(SCORES), hold=2)
    assert (seg["step"], seg["time"], seg["available"]) == (0, 2.0, 3.0)
    (seg,) = ttt.segments(_trace(SCORES), hold=1)
    assert seg["time"] == 1.0  # step 1 alone
    (seg,) = ttt.segments(_trace(SCORES), hold=3)
    assert seg["time"] == math.inf


def test_a_switch_starts_a_segment_and_the_hold_must_fit_inside_it():
    first, second = ttt.segments(_trace(SCORES, switch_at=[4]), hold=2)
    assert first["time"] == math.inf  # steps 3-4 straddle the switch
    assert second["step"] == 4 and second["time"] == math.inf  # 0.7 then 0.2
    first, second = ttt.segments(_trace(SCORES, switch_at=[4]), hold=1)
    assert first["time"] == 1.0
    assert second["time"] == 0.5  # from the start of step 4 (t = 2.0) to its end (t = 2.5)
    assert second["available"] == 1.0


def test_steps_after_the_end_do_not_count():
    (seg,) = ttt.segments(_trace([0.1, 0.6, np.nan, np.nan]), hold=2)
    assert seg["time"] == math.inf and seg["available"] == 1.0


def test_quantiles_count_the_targets_never_reached_as_infinite():
    assert ttt.quantile([1.0, 2.0, math.inf, math.inf], 0.5) == 2.0
    assert ttt.quantile([1.0, math.inf, math.inf], 0.5) == math.inf
    assert ttt.quantile([3.0, 1.0, 2.0, 4.0, 5.0], 0.9) == 5.0


def test_summary_fraction_never_and_ratio_to_the_oracle():
    segs = [{"episode": e, "step": 0, "goal": -1, "time": t, "available": 9.0}
            for e, t in enumerate([1.0, 2.0, 3.0, None])]
    s = ttt.summarize([segs], reference_median=1.0)
    assert s["segments"] == 4 and s["median"]["value"] == 2.0
    assert s["p90"]["value"] is None  # a quarter never reached: the 90th percentile is inf
    assert s["never"]["value"] == 0.25 and s["median_of_reached"] == 2.0
    assert s["ratio_to_oracle"] == 2.0
    assert 0.0 <= s["never"]["lo"] <= 0.25 <= s["never"]["hi"] <= 1.0
    assert ttt.summarize([segs], reference_median=math.inf)["ratio_to_oracle"] is None
    with pytest.raises(ValueError, match="hold=0"):
        ttt.segments(_trace(SCORES), hold=0)
