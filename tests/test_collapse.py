"""The collapse after success: what ``analysis.collapse`` counts as a fall, and
which logged quantities it sets before and at the fall."""

import pytest

from dyna_robot.analysis.collapse import collapse_of, collapse_summary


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


def test_robot_collapse_compares_the_fall_with_the_last_evaluation_at_the_threshold(tmp_path):
    """robot_collapse's reading of a run: the fall's evaluation against the last one at 0.9
    before it, from the run's trials.jsonl (written here by hand)."""
    import argparse
    import json

    from dyna_robot.infra.registry import experiment_module
    from dyna_robot.infra.robot_runs import run_dir_of

    module = experiment_module("robot_collapse")
    args = argparse.Namespace(out=str(tmp_path), quick=False)
    ok = {"success": 1.0, "start": [5, 0], "end_cell": [0, 8], "end_distance": 0.0, "end_speed": 0.3,
          "end_push": 1.0, "bumped_at_end": 0.0, "start_q": 5.0, "end_q": 1.0, "staying_return": 0.0,
          "end_best_return": 0.0}
    stuck = {**ok, "success": 0.0, "end_cell": [0, 5], "end_distance": 9.0, "end_speed": 0.0, "end_push": 0.2,
             "bumped_at_end": 1.0, "start_q": 9.0, "end_q": 12.0, "staying_return": -10.0, "end_best_return": 10.0}
    elsewhere = {**stuck, "end_cell": [3, 2], "end_q": -20.0}
    success = [0.2, 0.9, 1.0, 0.4, 1.0]
    evaluations = [[ok] * 2 + [stuck] * 8, [ok] * 9 + [stuck], [ok] * 10,
                   [ok] * 4 + [stuck] * 4 + [elsewhere] * 2, [ok] * 10]
    folder = run_dir_of(args, "robot_collapse", module.AGENT, 7)
    folder.mkdir(parents=True)
    steps = [0, 500, 1000, 1500, 2000]
    (folder / "trials.jsonl").write_text("".join(
        json.dumps({"step": s, "trials": t}) + "\n" for s, t in zip(steps, evaluations)))
    rows = [{"step": s, "eval_success": x} for s, x in zip(steps, success)]
    fall = module.at_the_fall(args, 7, rows)
    assert (fall["before_step"], fall["fall_step"], fall["peak_step"]) == (1000, 1500, 500)
    assert fall["recovered"] and fall["success_at"] == 0.4
    assert fall["at"]["failed"] == 6 and fall["at"]["failed_common_end"] == {"cell": [0, 5], "share": 4 / 6}
    assert fall["before"]["failed"] == 0
    assert fall["start_q_before"] == 5.0 and fall["start_q_at"] == 9.0  # median of 4 x 5.0 and 6 x 9.0
    assert len(fall["failed_trials"]) == 6 and fall["at"]["failed_best_return"] == 10.0
    assert fall["push_before"] == 1.0 and fall["push_at"] == pytest.approx(0.2)
    # a run that never fell, or never reached the threshold, has no fall
    assert module.at_the_fall(args, 7, [{"step": s, "eval_success": 0.95} for s in steps]) is None
    assert module.at_the_fall(args, 7, [{"step": s, "eval_success": 0.1} for s in steps]) is None


def test_an_agent_names_its_own_quantities():
    rows = [{**r, "critic_error": e} for r, e in zip(rows_of([1.0, 0.9, 0.0]), [0.1, 0.3, 2.0])]
    out = collapse_summary([rows], quantities=("critic_error",))
    assert set(out["changes"]) == {"critic_error"}  # alpha is not asked for
    assert out["per_run"][0]["before"]["critic_error"] == pytest.approx(0.2)
    assert out["changes"]["critic_error"]["median_at"] == pytest.approx(2.0)
    assert "critic_error" not in collapse_summary([rows])["changes"]  # not among the defaults
