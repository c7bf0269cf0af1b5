"""ament_python package `artforms_ros`; also pip-installable (pip install .[ros,test])."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "artforms_ros"

# The PyPI ROS 2 wheels are only for machines without a ROS distribution: a distribution's
# own rclpy must never be shadowed, so they are an optional extra.
ROS_WHEELS = [
    "ros-rclpy",
    "ros-rmw-fastrtps-cpp",
    "ros-std-msgs",
    "ros-std-srvs",
    "ros-geometry-msgs",
    "ros-sensor-msgs",
    "ros-diagnostic-msgs",
    "ros-visualization-msgs",
    "ros-trajectory-msgs",
    "ros-rosgraph-msgs",
    "ros-builtin-interfaces",
]

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=["artforms_ros", "artforms_ros.*", "servo_sim", "servo_sim.*",
                                    "task_sim", "task_sim.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.tgt") + glob("config/*.xml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    include_package_data=True,
    python_requires=">=3.11",   # enum.StrEnum; ROS 2 Jazzy and newer run 3.12
    install_requires=[
        "setuptools",
        "numpy>=1.24",
        "numba>=0.58",
        "pyyaml>=6",
        "matplotlib>=3.6",
        "rosbags>=0.10",
        "mcap>=1.1",
        "dask[distributed]>=2024.1",   # artforms sweep: an embedded LocalCluster or an existing scheduler
        "foxglove-sdk>=0.30",          # artforms run --foxglove: the run live in Foxglove (ros/foxglove_node.py)
    ],
    extras_require={
        "ros": ROS_WHEELS,
        # mcap_ros2 is only the tests' second opinion on the bags this package writes
        # websockets: the tests' Foxglove WebSocket client
        "test": ["pytest>=7", "mcap-ros2-support>=0.5", "websockets>=12"],
        # artforms view --out NAME.mp4 where no ffmpeg is on the PATH (its own ffmpeg binary)
        "video": ["imageio-ffmpeg>=0.4"],
        # artforms bench: an off-the-shelf IK library beside the planner and DLS (studies/ik_compare.py)
        "compare": ["ikpy>=3.3"],
    },
    zip_safe=True,
    maintainer="ARTFORMS-ROS developers",
    maintainer_email="artforms-ros@example.org",
    description="ARTFORMS-2 CMAC trajectory planner as a ROS 2 TASK/PRIM/SERVO hierarchy",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "artforms = artforms_ros.cli.main:main",
            "artforms_prim = artforms_ros.ros.prim_node:main",
            "task_sim = task_sim.task_node:main",
            "servo_sim = servo_sim.servo_node:main",
            "joint_command_bridge = servo_sim.bridge_node:main",
            "artforms_record = artforms_ros.ros.recorder_node:main",
            "hand_fk = artforms_ros.ros.hand_fk_node:main",
            "artforms_foxglove = artforms_ros.ros.foxglove_node:main",
        ],
    },
)
