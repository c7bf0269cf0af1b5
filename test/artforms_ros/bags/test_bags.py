"""artforms_ros.bags as a package: ROS-free."""

from __future__ import annotations


import numpy as np

from artforms_ros import bags


def test_core_modules_do_not_import_rclpy():
    import subprocess
    import sys
    code = ("import sys, artforms_ros.bags, artforms_ros.bags.cli, artforms_ros.core.contract, artforms_ros.studies.playback; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rosbag2_py')]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)
