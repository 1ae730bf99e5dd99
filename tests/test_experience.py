import numpy as np
import pytest

from dyna_robot.report.experience import COLUMNS, TransitionLog, load_transitions


def write_two_steps(path):
    with TransitionLog(path) as log:
        log.write(0, 0, 1, 0, 2, 0, 0.0, 0, 1)
        log.write([0, 1], 0, 2, [0, 3], [1, 3], [2, 1], [0.0, -1.0], [1, 3], [1, 3])


def test_round_trip_and_numpy_can_read_it_too(tmp_path):
    path = tmp_path / "experience.csv"
    write_two_steps(path)
    data = load_transitions(path)
    np.testing.assert_array_equal(data["x"], [0, 0, 3])
    np.testing.assert_array_equal(data["reward"], [0.0, 0.0, -1.0])
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    assert table.shape == (3, len(COLUMNS))


def test_rows_are_on_disk_before_the_log_is_closed(tmp_path):
    path = tmp_path / "experience.csv"
    log = TransitionLog(path)
    log.write(0, 0, 1, 0, 2, 0, 0.0, 0, 1)
    assert len(load_transitions(path)["lane"]) == 1  # read while still open
    log.close()


@pytest.mark.parametrize("mangle, message", [
    (lambda t: t.replace("lane,", "lame,"), "line 1: the header"),
    (lambda t: t[:-3], "truncated"),
    (lambda t: t.replace("0.0,0,1\n", "0.0,0\n", 1), "line 2: 8 fields"),
    (lambda t: t.replace("-1.0", "oops"), "line 4: reward = 'oops'"),
])
def test_malformed_files_are_rejected_naming_the_line(tmp_path, mangle, message):
    path = tmp_path / "experience.csv"
    write_two_steps(path)
    path.write_text(mangle(path.read_text()))
    with pytest.raises(ValueError, match=message):
        load_transitions(path)
