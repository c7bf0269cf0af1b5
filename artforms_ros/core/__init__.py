"""The ROS-free core: the learning planner (CMAC, arm, heuristics, critics, constraints), its configuration, metrics and the topic contract as data."""
