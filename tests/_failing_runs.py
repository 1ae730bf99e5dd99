"""A sweep run that fails as its configuration says, for the sweep's failure tests: a
small module of its own, so a worker process imports nothing else to run it."""

import errno

from dyna_robot.errors import DamagedFileError


def failing_run(config: dict, seed: int) -> dict:
    if config["kind"] == "damaged":
        raise DamagedFileError(f"{config['path']} is damaged or incomplete: cut short")
    if config["kind"] == "full":
        raise OSError(errno.ENOSPC, "No space left on device", config["path"])
    raise ZeroDivisionError("a bug")
