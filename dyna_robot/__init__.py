"""dyna_robot: a replication of "Using Neural Networks and Dyna Algorithm for Integrated
Planning, Reacting and Learning in Robotic Systems", carried up to MBPO and Dreamer.

Importing the package is cheap: numpy only. torch and gymnasium are imported by the
modules that need them.
"""

__version__ = "0.1.0"
