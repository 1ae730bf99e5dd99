"""What the Dreamer experiment scripts share with MBPO's (``mbpo.study``): runs as
(configuration, seed) through the sweep runner, each in ``figures/runs/<experiment>/<run>/``
with ``config.json``, ``metrics.csv`` and a git-ignored ``checkpoint.pt``."""

from __future__ import annotations

import base64

import numpy as np

from ..robot.multi_seed import run_agents
from .config import DreamerConfig
from .parts import ACT_DIM
from .replay import SequenceReplay
from .run import train

ENTRY = "dyna_robot.dreamer.study:sweep_entry"
# every Dreamer script's --quick: a tiny model and a few hundred steps, a check that
# everything runs (in CI), not a result
QUICK = dict(total_steps=240, init_steps=60, max_episode_steps=60, deter=32, stoch=4, classes=4,
             hidden=32, cnn_depth=4, image_size=16, batch_size=4, seq_len=8, horizon=5,
             imagine_starts=16, reward_bins=41, eval_every=120, eval_episodes=2,
             checkpoint_every=120, train_every=2)


def sweep_entry(spec: dict, seed: int) -> dict:
    """One Dreamer run for the sweep runner: ``spec`` = {"config": DreamerConfig fields,
    "run_dir", "label"}; resumes from the run's checkpoint where there is one."""
    config = DreamerConfig.from_dict(spec["config"])
    result = train(config, seed, spec["run_dir"], resume=True, progress=spec.get("progress", True),
                   label=spec["label"])
    return {"rows": result["rows"], "summary": result["summary"]}


def run_dreamer_agents(experiment: str, agents: dict, seeds, args, quick: bool) -> dict:
    """``mbpo.study.run_agents`` with Dreamer's entry: {label: [rows per seed]}."""
    return run_agents(experiment, agents, seeds, args, quick, fn=ENTRY)


def random_replay(config: DreamerConfig, steps: int, seed: int, hold: int = 8):
    """A replay of ``steps`` real steps of a random policy, stored as ``parts.DreamerModel``
    stores them. The policy holds each uniformly random action for ``hold`` steps
    (DEVIATION, our choice: a new random action every step makes the robot tremble in place, and a
    copy-the-last-frame predictor would be nearly right; held actions carry it across
    the maze and into walls)."""
    env = config.make_env()
    rng = np.random.default_rng(seed)
    replay = SequenceReplay(2 * steps + 2, config.obs_shape, config.obs_dtype, ACT_DIM)
    obs, _ = env.reset(seed=seed)
    replay.add(obs, np.zeros(ACT_DIM), 0.0, True, False)
    t, action = 0, np.zeros(ACT_DIM)
    for i in range(steps):
        if i % hold == 0:
            action = rng.uniform(-1.0, 1.0, ACT_DIM)
        obs, reward, terminated, _, _ = env.step(action)
        replay.add(obs, action, reward, False, terminated)
        t += 1
        if terminated or t >= config.max_episode_steps:
            obs, _ = env.reset()
            replay.add(obs, np.zeros(ACT_DIM), 0.0, True, False)
            t = 0
    return replay


def encode_frames(frames) -> dict:
    """uint8 frames -> a compact JSON-able record (base64 of the raw bytes)."""
    frames = np.ascontiguousarray(frames, dtype=np.uint8)
    return {"shape": list(frames.shape), "base64": base64.b64encode(frames.tobytes()).decode()}


def decode_frames(record: dict):
    return np.frombuffer(base64.b64decode(record["base64"]), dtype=np.uint8).reshape(record["shape"])
