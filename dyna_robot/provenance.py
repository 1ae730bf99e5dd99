"""What a result was computed with: the package, Python and the libraries whose
arithmetic enters a run's numbers, and the CPU.

Every experiment's JSON (``infra.experiment``) and every robot run's ``config.json``
(``robot.driver``) records it, so that a number that differs on a rerun can be told
apart: on the same machine and versions a run repeats bit for bit; on another CPU or
another build of torch or numpy the round-off differs, and in a robot run a difference
of one part in a million at the first update grows into other trajectories (a rerun of
Pendulum SAC seed 1 on another machine matched to 2e-6 at step 0 and reached the
threshold at 4,200 steps instead of 4,800). What must hold across machines is the
verdicts, not the curves.

It lives at the package's top level, beside ``seeding`` and ``errors``, because both
the robot layer and ``infra`` write it and neither should import the other for it.
Versions are read from the installed distributions' metadata, without importing the
libraries (torch alone takes seconds to import).
"""

from __future__ import annotations

import platform
from functools import lru_cache
from importlib import metadata
from pathlib import Path

from . import __version__

# the libraries whose numbers a run's results depend on (pymunk: the robot's physics;
# numba: the report's compiled kernels)
LIBRARIES = ("numpy", "torch", "gymnasium", "pymunk", "numba")


def machine() -> dict:
    """{"dyna_robot", "python", each of ``LIBRARIES`` (None where not installed), "cpu",
    "architecture"}, a fresh copy (read once per process)."""
    return dict(_machine())


@lru_cache(maxsize=1)
def _machine() -> dict:
    record = {"dyna_robot": __version__, "python": platform.python_version()}
    for name in LIBRARIES:
        try:
            record[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            record[name] = None
    record["cpu"] = cpu_name()
    record["architecture"] = platform.machine()
    return record


def cpu_name(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name: Linux's /proc/cpuinfo "model name" line, else what
    ``platform.processor()`` says (macOS, Windows), else the architecture."""
    try:
        for line in cpuinfo.read_text(errors="replace").splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name" and value.strip():
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"
