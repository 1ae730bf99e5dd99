"""dyna_robot: a replication of "Using Neural Networks and Dyna Algorithm for Integrated
Planning, Reacting and Learning in Robotic Systems", carried up to MBPO and Dreamer.

Importing the package is cheap: numpy and Gymnasium's registry. It registers the
package's environment ids (``worlds.registration``) by name, so
``gym.make("DynaRobot/Robot-v0")`` works after ``import dyna_robot``; pymunk and torch are
imported by the modules that need them, when an env or an agent is made.

Two names load their modules (and torch) when first used: ``dyna_robot.load(run_dir)``,
a trained robot agent as a policy with SB3's ``predict`` (``robot.policy``), and
``dyna_robot.evaluate(policy)``, which scores any such policy under the robot experiments'
protocol (``robot.scoring``).
"""

__version__ = "0.1.0"

from .worlds.registration import register_all as _register_all  # noqa: E402

_register_all()


_LAZY = {"load": "dyna_robot.robot.policy", "evaluate": "dyna_robot.robot.scoring"}


def __getattr__(name: str):
    """``load`` and ``evaluate``, imported on first use: ``import dyna_robot`` stays cheap."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'dyna_robot' has no attribute {name!r}")
