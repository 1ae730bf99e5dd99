"""The collapse after success (issue 20): what ``robot.collapse`` counts as a fall, and
which logged quantities it sets before and at the fall."""

import pytest

from dyna_robot.robot.collapse import collapse_of, collapse_summary


def rows_of(success, alpha=None):
    alpha = alpha or [0.1] * len(success)
    return [{"step": 500 * i, "eval_success": s, "alpha": a} for i, (s, a) in enumerate(zip(success, alpha))]


def test_a_run_that_never_reaches_the_threshold_has_no_collapse():
    assert collapse_of(rows_of([0.0, 0.5, 0.85, 0.6])) is None


def test_a_run_that_stays_good_reached_but_did_not_fall():
    out = collapse_of(rows_of([0.0, 0.95, 0.9, 0.7, 1.0]))  # 0.7 is above the collapse bound
    assert out["peak_step"] == 500 and out["collapse_step"] is None and out["before"] == {}


def test_the_fall_is_the_first_evaluation_at_or_under_the_bound_after_the_peak():
    # an early 0.0 before the peak is not a fall; the fall is at step 2000 (0.5)
    out = collapse_of(rows_of([0.0, 0.9, 1.0, 0.8, 0.5, 0.2, 0.95],
                              alpha=[9.0, 0.4, 0.2, 0.2, 0.05, 0.05, 0.1]))
    assert out["peak_step"] == 500 and out["collapse_step"] == 2000 and out["recovered"] is True
    assert out["before"]["alpha"] == pytest.approx((0.4 + 0.2 + 0.2) / 3)  # peak up to the fall
    assert out["at"]["alpha"] == pytest.approx(0.05)  # the fall and the evaluation after it


def test_a_quantity_the_run_did_not_log_is_left_out():
    out = collapse_of(rows_of([1.0, 0.0]))
    assert set(out["before"]) == {"alpha"} and out["recovered"] is False


def test_the_summary_counts_runs_and_in_how_many_falls_a_quantity_rose():
    runs = [rows_of([1.0, 0.0], alpha=[0.1, 0.3]), rows_of([1.0, 0.1], alpha=[0.2, 0.1]),
            rows_of([1.0, 1.0]), rows_of([0.2, 0.3])]
    out = collapse_summary(runs)
    assert (out["runs"], out["reached"], out["collapsed"], out["recovered"]) == (4, 3, 2, 0)
    assert out["changes"]["alpha"]["rose_in"] == 1 and out["changes"]["alpha"]["of"] == 2
    assert out["median_steps_peak_to_collapse"] == 500


def test_a_bound_at_or_above_the_threshold_is_refused():
    with pytest.raises(ValueError, match="below < threshold"):
        collapse_of(rows_of([1.0]), threshold=0.9, below=0.9)
