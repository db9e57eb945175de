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

  <!-- Runtime dependencies: every one the Python code imports, by its rosdep key
       (ros/rosdistro rosdep/python.yaml; the *-pip keys and mcap-ros2-support install from
       PyPI through rosdep's pip installer). -->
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
  <!-- launch/*.launch.py (ros2 launch) and the hardware bring-up's robot_state_publisher -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- bag_report writes its PNGs through Pillow (a matplotlib dependency) -->
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- JIT of the plant; moto_dynamics falls back to plain Python (much slower) without it
       or with MOTO_NO_JIT=1 -->
  <exec_depend>python3-numba</exec_depend>
  <!-- rosbag2 reader/writer with MCAP storage (bag_recorder, bag_player, bag_report) -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- metadata.yaml of the bags the recorder writes (moto_sim_node/bag/metadata.py) -->
  <exec_depend>python3-ruamel.yaml</exec_depend>
  <!-- independent MCAP reader (bagio's chunk check, tests); pulls in the mcap package -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- parameter sweeps (moto_control.offline.sweep): results table and progress bar -->
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!--
    No rosdep key (checked against ros/rosdistro rosdep/python.yaml), so from pip; the
    README's colcon section installs them:
      dask[distributed], distributed  (the sweep cluster, moto_control.offline.sweep; only the
                                       sweep needs it)
      mcap                            (comes with mcap-ros2-support)
  -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <test_depend>python3-sympy</test_depend>
  <test_depend>python3-flake8-builtins</test_depend>
  <test_depend>python3-flake8-comprehensions</test_depend>
  <test_depend>python3-flake8-docstrings</test_depend>
  <test_depend>python3-flake8-import-order</test_depend>
  <test_depend>python3-flake8-quotes</test_depend>
  <test_depend>pydocstyle</test_depend>
  <test_depend>python3-colcon-common-extensions</test_depend>
  <!-- Also used by the tests, from pip (no rosdep keys): colcon-core and colcon-ros at the
       pinned versions of requirements.txt (the colcon layout test), and yourdfpy (URDF
       parser). -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
