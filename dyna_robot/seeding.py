"""Independent random streams for one run, from one seed.

A run draws from several generators (the world's noise, network weights, minibatches,
action sampling, evaluation episodes). Deriving them as ``seed + k`` makes run ``s``'s
k-th stream the same as run ``s + k``'s 0-th: multi-seed results would then share draws
and not be independent samples. ``numpy.random.SeedSequence(seed).spawn(n)`` gives ``n``
children that are independent of each other and of every other seed's children (the
spawn key and the seed's entropy are both hashed into each child's state), so each named
stream below is one child of the run's seed.

Streams are named and spawned in a fixed order, so adding a name at the end of a tuple
leaves the earlier streams, and their numbers, as they were.
"""

from __future__ import annotations

import numpy as np


def spawn_streams(seed: int, names: tuple[str, ...]) -> dict[str, np.random.SeedSequence]:
    """One independent ``SeedSequence`` per name, children of ``SeedSequence(seed)``."""
    if len(set(names)) != len(names):
        raise ValueError(f"stream names must be distinct, got {names}")
    children = np.random.SeedSequence(int(seed)).spawn(len(names))
    return dict(zip(names, children))


def numpy_generator(stream: np.random.SeedSequence) -> np.random.Generator:
    """A numpy generator on the stream."""
    return np.random.default_rng(stream)


def integer_seeds(stream: np.random.SeedSequence, n: int) -> list[int]:
    """``n`` 32-bit integer seeds from the stream (for APIs that take an int, such as a
    Gymnasium env's ``reset(seed=...)``); the same ``n`` seeds every time it is asked."""
    return [int(s) for s in stream.generate_state(n, dtype=np.uint32)]


def torch_generator(stream: np.random.SeedSequence, device="cpu"):
    """A torch generator on ``device`` seeded from the stream (a 63-bit integer of it)."""
    import torch  # only the robot agents need torch

    seed = int(stream.generate_state(1, dtype=np.uint64)[0]) >> 1
    return torch.Generator(device=device).manual_seed(seed)
