"""dyna_robot: a replication of "Using Neural Networks and Dyna Algorithm for Integrated
Planning, Reacting and Learning in Robotic Systems", carried up to MBPO and Dreamer.

Importing the package is cheap: numpy and Gymnasium's registry. It registers the
package's environment ids (``worlds.registration``) by name, so
``gym.make("DynaRobot/Robot-v0")`` works after ``import dyna_robot``; pymunk and torch are
imported by the modules that need them, when an env or an agent is made.
"""

__version__ = "0.1.0"

from .worlds.registration import register_all as _register_all  # noqa: E402

_register_all()
