"""ARTFORMS-ROS: the ARTFORMS-2 CMAC trajectory planner (Rudolph 1992) and its ROS 2 hierarchy.

Folders by layer (docs/architecture.md): ``core`` (the ROS-free learning core and its
configuration), ``studies`` (experiments, reproduction, robustness, playback, benchmarks), ``bags``
(the bag format), ``ros`` (the nodes beside their parameter tables and their shared helpers),
``run`` (``artforms run``) and ``cli`` (the ``artforms`` command). Only ``ros``, ``run`` and
``cli`` import rclpy; the nodes are thin wrappers around ``core``.
"""

__version__ = "0.1.0"
