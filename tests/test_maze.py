import numpy as np
import pytest

from dyna_robot.worlds import DOWN, LEFT, RIGHT, UP, GridWorld, dyna_maze, parse_maze, shortest_path_length


def test_dyna_maze_layout_matches_report_fig_2():
    maze = dyna_maze()
    assert maze.shape == (6, 9)
    assert maze.start == (2, 0) and maze.goal == (0, 8)
    assert sorted(map(tuple, np.argwhere(maze.obstacles).tolist())) == sorted(
        [(1, 2), (2, 2), (3, 2), (0, 7), (1, 7), (2, 7), (4, 5)])


def test_shortest_path_is_14_steps():
    assert shortest_path_length(dyna_maze()) == 14


def test_other_mazes_load_the_same_way():
    maze = parse_maze("S.X\n..G\n")
    assert maze.shape == (2, 3) and maze.obstacles[0, 2]
    assert shortest_path_length(maze) == 3


@pytest.mark.parametrize("text, message", [
    ("...\n..G\n", "exactly one start S"),
    ("S..\n...\n", "exactly one goal G"),
    ("S.S\n..G\n", "exactly one start S, found 2"),
    ("SGG\n...\n", "exactly one goal G, found 2"),
    ("S..\n.G\n", "ragged"),
    ("S.?\n..G\n", "unknown character '?'"),
    ("S#.\n##G\n", "cannot be reached"),
    ("", "empty"),
])
def test_bad_maps_raise_value_error_saying_what_is_wrong(text, message):
    with pytest.raises(ValueError, match=message):
        parse_maze(text)


def test_moves_at_edges_and_obstacles_stay_in_place():
    world = GridWorld()
    m = world.maze
    rng = np.random.default_rng(0)

    def move(cell, action):
        s2, r, term = world.step(np.arange(1), np.array([m.state(*cell)]), np.array([action]), rng)
        return m.cell(s2[0])

    assert move((2, 0), LEFT) == (2, 0)  # west edge
    assert move((5, 4), DOWN) == (5, 4)  # south edge
    assert move((2, 1), RIGHT) == (2, 1)  # obstacle at (2, 2)
    assert move((1, 6), RIGHT) == (1, 6)  # obstacle at (1, 7)
    assert move((2, 0), UP) == (1, 0)  # a free move
    assert move((3, 5), DOWN) == (3, 5)  # obstacle at (4, 5)


def test_goal_reward_and_termination_and_optional_bump_penalty():
    rng = np.random.default_rng(0)
    world = GridWorld(bump_reward=-1.0)
    below_goal = world.maze.state(1, 8)
    s2, r, term = world.step(np.arange(2), np.array([below_goal, below_goal]), np.array([UP, RIGHT]), rng)
    assert s2[0] == world.goal_state and r[0] == 1.0 and term[0]
    assert s2[1] == below_goal and r[1] == -1.0 and not term[1]
    plain = GridWorld()
    assert plain.step(np.arange(1), np.array([below_goal]), np.array([RIGHT]), rng)[1][0] == 0.0


@pytest.mark.parametrize("p", [1.0, 0.8, 0.5, 0.0])
def test_action_applied_with_probability_p_else_one_of_the_other_three(p):
    world = GridWorld(p=p)
    rng = np.random.default_rng(1)
    n = 200_000
    applied = world.applied_actions(np.full(n, UP), rng)
    share = np.bincount(applied, minlength=4) / n
    assert abs(share[UP] - p) < 0.005
    # the slips spread evenly over DOWN, RIGHT, LEFT
    np.testing.assert_allclose(share[1:], (1 - p) / 3, atol=0.005)


@pytest.mark.parametrize("p", [-0.1, 1.5])
def test_p_outside_unit_interval_is_an_error(p):
    with pytest.raises(ValueError, match="P is a probability"):
        GridWorld(p=p)


def test_a_world_with_a_p_per_lane_moves_each_lane_with_its_own_p():
    from dyna_robot.worlds import GridWorldPerLane
    world = GridWorldPerLane([1.0] * 200 + [0.5] * 200)
    rng = np.random.default_rng(0)
    lanes = np.arange(400)
    states = np.full(400, 10)
    applied_right = np.zeros(400)
    for _ in range(50):
        x2, _, _ = world.step(lanes, states, np.full(400, 2), rng)  # RIGHT from cell 10
        applied_right += x2 == world.next_state[10, 2]
    assert (applied_right[:200] == 50).all()  # P = 1: the chosen action, always
    assert abs(applied_right[200:].mean() / 50 - 0.5) < 0.03  # P = 0.5: half the time
    with pytest.raises(ValueError, match="P"):
        GridWorldPerLane([1.0, 1.5])
    with pytest.raises(ValueError):
        GridWorldPerLane([])
