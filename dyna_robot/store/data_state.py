"""A run's saved state as data only: reading it back cannot run code.

A pickle (and ``torch.load`` without ``weights_only``) runs whatever the file tells it
to while it reads; a checkpoint planted in a shared or downloaded run folder would run
its payload on ``--resume``. Here a state -- nested dicts, lists and tuples of numbers,
strings, numpy arrays and torch tensors -- is one ``numpy.savez`` archive:

* ``format``: this format's name and version;
* ``identity``: the run's identity as JSON, read and checked before anything else;
* ``tree``: the state's structure as JSON, each array or tensor a reference to an entry;
* ``0``, ``1``, ...: the arrays, read with ``allow_pickle=False`` (an object array, the one
  kind of ``.npy`` that holds a pickle, is refused by numpy itself).

Every container is tagged in the tree, so what comes back is what was saved: tuples stay
tuples, integer keys (a torch optimiser's) stay integers, numpy scalars keep their
dtype, a tensor its dtype, device and ``requires_grad``, and Python integers of any size
(a generator's 128-bit state) stay exact. Anything else is refused when saving, naming
where in the state it is, so nothing is ever saved that cannot be read back. Torch is
imported only to restore a tensor: the report's numpy-only runs never need it.
"""

from __future__ import annotations

import json
import sys
from typing import IO

import numpy as np

FORMAT = "dyna_robot data-only state, version 1"


def write(f: IO[bytes], identity, state) -> None:
    """Save ``state`` (and ``identity``, JSON-able) into the open binary file ``f``."""
    arrays: list[np.ndarray] = []
    tree = _encode(state, arrays, "state")
    entries = {"format": _text(FORMAT),
               "identity": _text(json.dumps(_encode(identity, None, "identity"))),
               "tree": _text(json.dumps(tree))}
    entries.update({str(i): a for i, a in enumerate(arrays)})
    np.savez(f, **entries)


def is_data_state(head: bytes) -> bool:
    """Whether a file that starts with ``head`` may be one (a zip archive, as ``savez`` writes)."""
    return head.startswith(b"PK\x03\x04")


class Reader:
    """An opened saved state: ``identity()`` first, then, once it is checked, ``state()``.

    Raises ``ValueError`` (a bad archive, entry or tree) or ``KeyError`` (an entry
    missing) for a file that is not a whole saved state; the caller names the file."""

    def __init__(self, f: IO[bytes]):
        self._npz = np.load(f, allow_pickle=False)
        if _json(self._npz, "format") != FORMAT:
            raise ValueError("it is not a saved state of this package (or of another version)")

    def identity(self):
        return _decode(json.loads(_json(self._npz, "identity")), None)

    def state(self):
        return _decode(json.loads(_json(self._npz, "tree")), self._npz)

    def close(self) -> None:
        self._npz.close()


def _text(s: str) -> np.ndarray:
    return np.frombuffer(s.encode(), dtype=np.uint8)


def _json(npz, name: str) -> str:
    return npz[name].tobytes().decode()


def _torch():
    return sys.modules.get("torch")  # a tensor can only exist where torch is imported


def _encode(obj, arrays: list | None, where: str):
    """JSON for ``obj``: plain values as they are, every container and array tagged."""
    if arrays is not None and isinstance(obj, (np.ndarray, np.generic)):  # before float: a
        array = np.asarray(obj)  # numpy float64 is also a Python float, and keeps its type here
        if array.dtype.hasobject:
            raise TypeError(f"{where}: an array of Python objects cannot be saved as data")
        arrays.append(array)
        return {"scalar" if isinstance(obj, np.generic) else "array": len(arrays) - 1}
    if arrays is None and isinstance(obj, np.generic):  # an identity is JSON: a plain number
        return _encode(obj.item(), None, where)
    if obj is None or type(obj) in (bool, int, float, str):
        return obj
    for plain in (bool, int, float, str):  # a subclass (an IntEnum) as the plain value
        if isinstance(obj, plain):
            return plain(obj)
    if isinstance(obj, dict):
        return {"dict": [[_encode(k, arrays, where), _encode(v, arrays, f"{where}[{k!r}]")]
                         for k, v in obj.items()]}
    if isinstance(obj, (list, tuple)):
        items = [_encode(v, arrays, f"{where}[{i}]") for i, v in enumerate(obj)]
        return {"tuple": items} if isinstance(obj, tuple) else {"list": items}
    torch = _torch()
    if arrays is not None and torch is not None and isinstance(obj, torch.Tensor):
        t = obj.detach().cpu()
        try:
            data = t.numpy()
        except TypeError:  # a dtype numpy lacks (bfloat16): its bits, as integers of its size
            bits = {1: torch.uint8, 2: torch.int16, 4: torch.int32, 8: torch.int64}
            data = t.view(bits[t.element_size()]).numpy()
        arrays.append(data)
        return {"tensor": len(arrays) - 1, "dtype": str(t.dtype).removeprefix("torch."),
                "device": str(obj.device), "grad": bool(obj.requires_grad)}
    raise TypeError(f"{where}: a {type(obj).__name__} cannot be saved as data (numbers, strings, "
                    "arrays, tensors, and dicts, lists and tuples of them can)")


def _decode(node, npz):
    if not isinstance(node, dict):
        if isinstance(node, list):  # every list is tagged when saved: this is not our tree
            raise ValueError("the saved tree has an untagged list")
        return node
    if len(node) == 1 and "dict" in node:
        return {_decode(k, npz): _decode(v, npz) for k, v in node["dict"]}
    if len(node) == 1 and "list" in node:
        return [_decode(v, npz) for v in node["list"]]
    if len(node) == 1 and "tuple" in node:
        return tuple(_decode(v, npz) for v in node["tuple"])
    if npz is not None and len(node) == 1 and "array" in node:
        return npz[str(int(node["array"]))]
    if npz is not None and len(node) == 1 and "scalar" in node:
        return npz[str(int(node["scalar"]))][()]
    if npz is not None and "tensor" in node:
        import torch

        dtype = getattr(torch, str(node["dtype"]), None)
        if not isinstance(dtype, torch.dtype):
            raise ValueError(f"the saved tree names no torch dtype {node['dtype']!r}")
        data = npz[str(int(node["tensor"]))]
        if not (data.flags.c_contiguous and data.flags.writeable):  # (a 0-d array stays 0-d)
            data = data.copy(order="C")
        t = torch.from_numpy(data)
        t = t.view(dtype) if t.dtype != dtype else t
        t = t.to(torch.device(str(node["device"])))
        return t.requires_grad_(True) if node["grad"] else t
    raise ValueError(f"the saved tree has a node this reader does not know ({sorted(node)[:3]})")
