<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>moto_sim_node</name>
  <version>0.1.0</version>
  <description>
    Riderless motorcycle (Rutgers pocket bike) simulator and controller for ROS 2 Jazzy:
    a Lagrangian plant with tyre slip (moto_dynamics), trajectory-tracking and path-following
    controllers (moto_control), and the ROS nodes and bag tools that connect them (moto_sim_node).
  </description>
  <maintainer email="eng@moto.example">moto engineers</maintainer>
  <license>Apache-2.0</license>

  <!-- Runtime dependencies: every one the Python code imports, by rosdep key. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!--
    Also needed at run time, but with no rosdep key, so they come from pip
    (requirements.txt; in a Jazzy workspace: pip install rosbags mcap mcap-ros2-support numba):
      rosbags            (rosbag2 reader/writer with MCAP storage: bag_recorder, bag_player)
      mcap, mcap-ros2-support  (independent MCAP reader: bag_report, tests)
      numba              (JIT for the plant; moto_dynamics falls back to plain Python,
                          much slower, when it is missing or MOTO_NO_JIT=1)
    They are deliberately not declared as exec_depend: an unknown key breaks
    `rosdep install`.
  -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-sympy</test_depend>
  <!-- Also used by the tests, from pip (no rosdep keys): pytest-timeout, colcon-core,
       colcon-ros, flake8 plugins, yourdfpy (URDF parser); see requirements.txt. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
