"""ROS 2 launch file: the TASK/PRIM/SERVO hierarchy plus a recorder (what ``artforms run`` does).

    ros2 launch artforms_ros hierarchy_launch.py [config:=seed_3joint_chained.yaml] [segments:=100]
        [record:=true] [bag:=bags/run_1] [output_dir:=runs/launch]

Needs a ROS 2 distribution (launch, launch_ros); set ROS_DOMAIN_ID. On one machine (discovery
range unset or LOCALHOST, no Fast DDS profile of your own) the nodes get the shipped profile
config/fastdds_localhost.xml (loopback + shared memory only, artforms_ros/dds.py) as with
``artforms run``; for several machines set ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET. The whole
launch shuts down when ``task_sim`` exits (an OnProcessExit handler), which stops PRIM (it saves
its memory and summary.json), SERVO and the recorder with SIGINT.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, LogInfo, RegisterEventHandler, SetEnvironmentVariable
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    config = LaunchConfiguration("config")
    segments = LaunchConfiguration("segments")
    record = LaunchConfiguration("record")
    bag = LaunchConfiguration("bag")
    output_dir = LaunchConfiguration("output_dir")

    feedforward = LaunchConfiguration("feedforward_file")
    servo = Node(package="artforms_ros", executable="servo_sim", name="servo_sim", output="screen",
                 parameters=[{"config_file": config, "feedforward_file": feedforward}])
    prim = Node(package="artforms_ros", executable="artforms_prim", name="artforms_prim", output="screen",
                parameters=[{"config_file": config, "output_dir": output_dir}])
    task = Node(package="artforms_ros", executable="task_sim", name="task_sim", output="screen",
                parameters=[{"config_file": config, "segments": segments, "output_dir": output_dir}])
    recorder = Node(package="artforms_ros", executable="artforms_record", name="bag_recorder", output="screen",
                    parameters=[{"output": bag, "queue_depth": 1000}], condition=IfCondition(record))

    from artforms_ros.dds import fastdds_env

    dds = [SetEnvironmentVariable(k, v) for k, v in fastdds_env().items()]
    return LaunchDescription(dds + [
        DeclareLaunchArgument("config", default_value="seed_3joint_chained.yaml",
                              description="configuration YAML (path or shipped name)"),
        DeclareLaunchArgument("segments", default_value="0", description="path segments (0 = max_passes)"),
        DeclareLaunchArgument("record", default_value="true", description="record every contract topic"),
        DeclareLaunchArgument("bag", default_value="bags/run_launch", description="bag directory (must not exist)"),
        DeclareLaunchArgument("output_dir", default_value="runs/launch",
                              description="metrics.csv, summary.json, memory.npz"),
        DeclareLaunchArgument("feedforward_file", default_value="runs/launch/servo_feedforward.npz",
                              description="the SERVO's learned CMAC feedforward (loaded if present, saved)"),
        recorder,
        servo,
        prim,
        task,
        RegisterEventHandler(OnProcessExit(target_action=task, on_exit=[
            LogInfo(msg="task_sim finished: shutting the hierarchy down"),
            EmitEvent(event=Shutdown(reason="task_sim finished")),
        ])),
    ])
