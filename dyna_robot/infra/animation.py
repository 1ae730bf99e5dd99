"""Episodes as animated GIFs, for people to watch the robot (Pillow, which matplotlib
already depends on, writes the file)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_gif(frames, path: str | Path, fps: int = 10) -> Path:
    """Write RGB frames (each an (H, W, 3) uint8 array) to an animated GIF that loops."""
    from PIL import Image

    frames = [np.asarray(f, dtype=np.uint8) for f in frames]
    if not frames:
        raise ValueError("write_gif needs at least one frame")
    if fps <= 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images = [Image.fromarray(f) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps),
                   loop=0, optimize=False)
    return path


def record_episode(env, policy, path: str | Path, seed: int = 0, max_steps: int = 200,
                   fps: int = 10, options: dict | None = None) -> dict:
    """Run one episode of a Gymnasium env with ``render_mode="rgb_array"`` under
    ``policy(observation) -> action`` and write it as a GIF; returns the episode's
    return, length and success. ``options`` go to ``env.reset`` (the robot maze's
    ``{"cell": (row, col)}`` start)."""
    obs, info = env.reset(seed=seed, options=options)
    frames, total, steps = [env.render()], 0.0, 0
    for steps in range(1, max_steps + 1):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        frames.append(env.render())
        if terminated or truncated:
            break
    write_gif(frames, path, fps)
    return {"return": total, "steps": steps, "is_success": bool(info.get("is_success", False))}
