"""A robot run killed mid-way, for the resume tests of MBPO and Dreamer: a script for a
fresh interpreter that trains and SIGKILLs itself right after its second checkpoint."""

import subprocess
import sys
import textwrap

KILLER = textwrap.dedent("""
    import os, signal, sys
    from dyna_robot.store.checkpoint import Checkpoint
    from {package} import {config}, train
    original = Checkpoint.save
    calls = []
    def save_then_die(self, state):
        original(self, state)
        calls.append(1)
        if len(calls) == 2:  # killed after the second checkpoint, mid-run, no clean-up
            os.kill(os.getpid(), signal.SIGKILL)
    Checkpoint.save = save_then_die
    train({config}(**eval(sys.argv[1])), seed=int(sys.argv[3]), out_dir=sys.argv[2], progress=False)
""")


def run_killed(package: str, config: str, settings: dict, out_dir, seed: int):
    """Run ``package.train(config(**settings))`` in a subprocess that dies after its second
    checkpoint; returns the finished process (its return code is -9 if it was killed)."""
    script = KILLER.format(package=package, config=config)
    return subprocess.run([sys.executable, "-c", script, repr(settings), str(out_dir), str(seed)],
                          capture_output=True, text=True, timeout=300)
