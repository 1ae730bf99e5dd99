"""The robot world: the report's maze as a continuous pymunk world, beside the
grid world it came from, with a few frames of the 64 x 64 pixel observation along a
scripted shortest route; the route is also written as ``robot_world.gif`` beside the PNG.

Report §6 names it as future work ("Model more complex problems, such as robotic tasks, in
a similar way to the modeling of the 'Robot in a Maze' problem"): built here, so its
verdict is "future work, built", with what was measured -- one map, two worlds: the robot
world has the grid world's walls and obstacles, and the grid's shortest route, driven cell
by cell, takes the robot to G (a deterministic check, n = 1).
"""

from __future__ import annotations

import numpy as np

from dyna_robot.infra.animation import write_gif
from dyna_robot.stats import intervals
from dyna_robot.infra.experiment import FUTURE_WORK, Experiment, claim, main, output_dir
from dyna_robot.infra.plotting import save, subplots
from dyna_robot.worlds import dyna_maze, shortest_path
from dyna_robot.worlds.robot_env import OBSTACLE, RobotMazeEnv

SHOWN_FRAMES = 5


def scripted_route(env, max_steps=200):
    """Steer for the centre of each cell of the shortest route in turn; returns the
    pixel observations, the large renders and whether G was reached."""
    world = env.world
    route = shortest_path(world.maze)[1:]
    obs, _ = env.reset(seed=0)
    observations, renders, k, reached = [obs], [env.render()], 0, False
    for _ in range(max_steps):
        row, col = route[k]
        offset = np.array([col + 0.5, row + 0.5]) - np.array(world.body.position)
        if np.hypot(*offset) < 0.2 and k < len(route) - 1:
            k += 1
            continue
        obs, _, reached, _, _ = env.step(np.clip(2.0 * offset, -1, 1).astype(np.float32))
        observations.append(obs)
        renders.append(env.render())
        if reached:
            break
    return observations, renders, reached


def run(args) -> dict:
    maze = dyna_maze()
    env = RobotMazeEnv(observation="pixels", render_mode="rgb_array", render_size=180)
    observations, renders, reached = scripted_route(env)
    # the rendered world at every cell centre: obstacle colour exactly where the map has one
    raster = env.render_raster
    n_rows, n_cols = maze.shape
    image = raster.background
    centres = [(row, col) for row in range(n_rows) for col in range(n_cols)]
    drawn = np.array([np.allclose(image[int(raster.offset[1] + (r + .5) * raster.scale),
                                        int(raster.offset[0] + (c + .5) * raster.scale)], OBSTACLE)
                      for r, c in centres]).reshape(n_rows, n_cols)
    same = bool(np.array_equal(drawn, maze.obstacles))
    write_gif(renders, output_dir(args) / "robot_world.gif", fps=8)
    picks = np.linspace(0, len(observations) - 1, SHOWN_FRAMES).astype(int)
    claims = [one_map_two_worlds(same, reached, len(observations) - 1)]
    # the frames themselves are redrawn by ``plot`` (the route is deterministic), so the
    # JSON stays small
    return {"series": {"frame_steps": picks, "control_steps": len(observations) - 1},
            "claims": claims, "config": {"pixel_size": 64, "render_size": 180, "gif": "robot_world.gif"}}


def plot(record, path):
    s = record["series"]
    env = RobotMazeEnv(observation="pixels", render_mode="rgb_array", render_size=180)
    observations, renders, _ = scripted_route(env)
    frames = [observations[i] for i in s["frame_steps"]]
    fig, axes = subplots(1, 2 + len(frames), width=3.0 * (2 + len(frames)), height=3.2)
    maze = dyna_maze()
    axes[0, 0].imshow(maze.obstacles.astype(float), cmap="Greys", vmin=0, vmax=1.4)
    for (r, c), letter in ((maze.start, "S"), (maze.goal, "G")):
        axes[0, 0].text(c, r, letter, ha="center", va="center", weight="bold")
    axes[0, 0].set_title("the grid world (Fig. 2)")
    axes[0, 1].imshow(renders[0])
    axes[0, 1].set_title("the robot world (render)")
    for ax, frame, step in zip(axes[0, 2:], frames, s["frame_steps"]):
        ax.imshow(frame, interpolation="nearest")
        ax.set_title(f"pixels, step {step}")
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
        ax.grid(False)
    fig.suptitle("The robot world: one map, two worlds; 64 x 64 observations along the shortest "
                 "route (robot_world.gif: the whole route)", fontsize=10)
    save(fig, path)


# -- the claim: future work, built -----------------------------------------------------------
#
# report §6: "Model more complex problems, such as robotic tasks" -- the report never ran
# one, so there is no report claim to judge: the verdict is FUTURE_WORK, and the check of
# ours (same map, route reaches G) is said in the evidence, measured exactly (the scripted
# route is deterministic).


def one_map_two_worlds(same, reached, control_steps) -> dict:
    """(ours) One map, two worlds."""
    check = "holds" if same and reached else "FAILS"
    return claim(
        "(ours) One map, two worlds: the robot world has the grid world's walls and obstacles, "
        "and the grid's shortest route takes the robot to G (report §6's future work: "
        "\"robotic tasks\", built).",
        FUTURE_WORK,
        f"our check {check}: obstacle cells drawn where the map has them: {same}; the scripted "
        f"shortest route reaches G: {reached}, in {control_steps} control steps (14 grid moves)",
        measure=intervals.exact(control_steps, unit="control steps to G",
                                why="a scripted, deterministic route"))


EXPERIMENT = Experiment(
    name="robot_world", report_figure="§6 (robotic task)", group="robot",
    title="The robot world beside the grid world, with pixel observations", run=run, plot=plot,
    minutes=0.05, doc=__doc__)

if __name__ == "__main__":
    raise SystemExit(main(EXPERIMENT))
