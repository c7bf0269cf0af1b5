"""ARTFORMS-ROS: the ARTFORMS-2 CMAC trajectory planner (Rudolph 1992) and its ROS 2 hierarchy.

The algorithmic core (cmac, arm, heuristics, critics, constraints, planner, metrics, experiment)
never imports rclpy; the *_node modules are thin wrappers.
"""

__version__ = "0.1.0"
