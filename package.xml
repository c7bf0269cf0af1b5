<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>artforms_ros</name>
  <version>0.1.0</version>
  <description>
    ARTFORMS-2 (Rudolph 1992): CMAC-based trajectory planning for redundant planar arms,
    run as a TASK / PRIM / SERVO hierarchy of rclpy nodes, with MCAP recording and
    playback training.
  </description>
  <maintainer email="artforms-ros@example.org">ARTFORMS-ROS developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <!-- rosbags and mcap have no system package: rosdep pip keys (without them: pip install rosbags mcap) -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <exec_depend>ffmpeg</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- the tests check bags against the mcap_ros2 reader too -->
  <test_depend>python3-mcap-ros2-support-pip</test_depend>
  <test_depend>python3-websockets</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
