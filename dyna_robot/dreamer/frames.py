"""Frames in a JSON file: uint8 images as base64 of their raw bytes (the imagination
experiment keeps its example frames beside its numbers, so the figure can be redrawn)."""

from __future__ import annotations

import base64

import numpy as np


def encode_frames(frames) -> dict:
    """uint8 frames -> a compact JSON-able record (base64 of the raw bytes)."""
    frames = np.ascontiguousarray(frames, dtype=np.uint8)
    return {"shape": list(frames.shape), "base64": base64.b64encode(frames.tobytes()).decode()}


def decode_frames(record: dict):
    return np.frombuffer(base64.b64decode(record["base64"]), dtype=np.uint8).reshape(record["shape"])
