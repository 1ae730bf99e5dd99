"""The line a robot run prints at each evaluation: success only where the task reports
it, and the seconds left at the recent pace."""

from dyna_robot.robot.driver import progress_line


def _row(step, wall_s, success=float("nan")):
    return {"step": step, "wall_s": wall_s, "eval_success": success, "eval_return": -150.0,
            "updates": step}


def test_a_task_without_success_prints_none_and_the_time_left_follows_the_recent_pace():
    rows = [_row(0, 0.0), _row(500, 1.0), _row(1000, 11.0)]  # 1 s, then 10 s per 500 steps
    line = progress_line("SAC seed 1", rows, total_steps=2000)
    assert "success" not in line and "nan" not in line
    assert line.startswith("[SAC seed 1] step 1000/2000") and "about 20 s left" in line
    assert "left" not in progress_line("SAC seed 1", rows[:1], 2000)  # no pace yet
    assert "left" not in progress_line("SAC seed 1", [_row(0, 0.0), _row(2000, 5.0)], 2000)


def test_the_robot_maze_prints_its_success():
    line = progress_line("MBPO seed 0", [_row(0, 0.0, 0.0), _row(500, 3.0, 0.9)], 6000)
    assert "eval success 0.9" in line
