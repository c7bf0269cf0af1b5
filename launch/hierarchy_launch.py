"""ROS 2 launch file: the TASK/PRIM/SERVO hierarchy plus a recorder (what ``artforms run`` does).

    ros2 launch artforms_ros hierarchy_launch.py [config:=seed_3joint_chained.yaml] [segments:=100]
        [namespace:=/arm_left] [joint_names:=shoulder,elbow,wrist] [record:=true] [bag:=bags/run_1]
        [output_dir:=runs/launch_1]

``namespace``: every node of the hierarchy in it (several arms on one domain: one launch per arm,
each in its own namespace). ``joint_names``: the arm's joint names, comma-separated, base to
hand (default ``joint_1 .. joint_n``). ``bag`` and ``output_dir`` default to new names of this
launch (``bags/run_<time>_<pid>``, ``runs/launch_<time>_<pid>``), so a second launch records a
bag of its own instead of failing on the first one's; give ``output_dir`` of an earlier launch
to continue it (PRIM and TASK resume).

Needs a ROS 2 distribution (launch, launch_ros); set ROS_DOMAIN_ID to one of the run's own
(``artforms run`` leases one). On one machine (discovery range unset or LOCALHOST, no Fast DDS
profile of your own) the nodes get the shipped profile config/fastdds_localhost.xml (loopback +
shared memory only, artforms_ros/ros/dds.py) as with ``artforms run``; for several machines set
ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET. The whole launch shuts down when ``task_sim`` exits (an
OnProcessExit handler), which stops PRIM (it saves its memory and summary.json), SERVO and the
recorder with SIGINT.
"""

import os
import time

from launch import LaunchDescription
from launch.actions import (DeclareLaunchArgument, EmitEvent, LogInfo, OpaqueFunction, RegisterEventHandler,
                            SetEnvironmentVariable)
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def joint_names_argument(text: str) -> list:
    """``shoulder,elbow,wrist`` (or ``[shoulder, elbow, wrist]``, quotes allowed) -> the names;
    empty -> [] (the nodes' default names)."""
    text = text.strip().strip("[]")
    return [s.strip().strip("'\"") for s in text.split(",") if s.strip().strip("'\"")]


def launch_stamp() -> str:
    """What makes this launch's default bag and output names its own."""
    return f"{time.strftime('%Y%m%d_%H%M%S')}_{os.getpid()}"


def is_true(text: str) -> bool:
    return text.strip().lower() in ("1", "true", "yes", "on")


def _hierarchy(context):
    def arg(name: str) -> str:
        return LaunchConfiguration(name).perform(context)

    stamp = launch_stamp()
    ns = arg("namespace")
    names = joint_names_argument(arg("joint_names"))
    output_dir = arg("output_dir") or f"runs/launch_{stamp}"
    bag = arg("bag") or f"bags/run_{stamp}"
    common = {"config_file": arg("config"), **({"joint_names": names} if names else {})}
    feedforward = arg("feedforward_file") or os.path.join(output_dir, "servo_feedforward.npz")
    servo = Node(package="artforms_ros", executable="servo_sim", name="servo_sim", namespace=ns, output="screen",
                 parameters=[{**common, "feedforward_file": feedforward}])
    prim = Node(package="artforms_ros", executable="artforms_prim", name="artforms_prim", namespace=ns,
                output="screen", parameters=[{**common, "output_dir": output_dir,
                                              "autosave_period": float(arg("autosave_period"))}])
    task = Node(package="artforms_ros", executable="task_sim", name="task_sim", namespace=ns, output="screen",
                parameters=[{**common, "segments": int(arg("segments")), "output_dir": output_dir,
                             "prim_node": "artforms_prim"}])
    actions = [LogInfo(msg=f"artforms hierarchy in namespace '{ns or '/'}', output {output_dir}"
                           + (f", bag {bag}" if is_true(arg("record")) else ", not recording"))]
    if is_true(arg("record")):
        actions.append(Node(package="artforms_ros", executable="artforms_record", name="bag_recorder", namespace=ns,
                            output="screen", parameters=[{"output": bag, "queue_depth": 1000}]))
    actions += [servo, prim, task, RegisterEventHandler(OnProcessExit(target_action=task, on_exit=[
        LogInfo(msg="task_sim finished: shutting the hierarchy down"),
        EmitEvent(event=Shutdown(reason="task_sim finished")),
    ]))]
    return actions


def generate_launch_description():
    from artforms_ros.ros.dds import fastdds_env

    dds = [SetEnvironmentVariable(k, v) for k, v in fastdds_env().items()]
    return LaunchDescription(dds + [
        DeclareLaunchArgument("config", default_value="seed_3joint_chained.yaml",
                              description="configuration YAML (path or shipped name)"),
        DeclareLaunchArgument("segments", default_value="0", description="path segments (0 = max_passes)"),
        DeclareLaunchArgument("namespace", default_value="", description="namespace of every node (one per arm)"),
        DeclareLaunchArgument("joint_names", default_value="",
                              description="joint names, comma-separated, base to hand ('' = joint_1 .. joint_n)"),
        DeclareLaunchArgument("record", default_value="true", description="record every contract topic"),
        DeclareLaunchArgument("bag", default_value="",
                              description="bag directory, must not exist "
                                          "('' = bags/run_<time>_<pid>, new each launch)"),
        DeclareLaunchArgument("output_dir", default_value="",
                              description="metrics.csv, summary.json, memory.npz ('' = runs/launch_<time>_<pid>; "
                                          "an existing one is continued)"),
        DeclareLaunchArgument("autosave_period", default_value="30.0",
                              description="PRIM saves its memory this often, s (and every few segments)"),
        DeclareLaunchArgument("feedforward_file", default_value="",
                              description="the SERVO's learned CMAC feedforward, loaded if present and saved "
                                          "('' = <output_dir>/servo_feedforward.npz)"),
        OpaqueFunction(function=_hierarchy),
    ])
