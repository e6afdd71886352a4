<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hdd_spindle_sim</name>
  <version>0.1.0</version>
  <description>
    ROS 2 virtual spindle test rig for hard-disk-drive spindle systems (Yang and Chen 2002):
    a flexible rotating-disk / ball-bearing spindle simulator, virtual laser-Doppler vibrometer,
    instrumented hammer, run-up sweep, FRF analyzer and rosbag2-compatible recorder.
    One ament_cmake package holds the interfaces (msg_defs/) and the Python nodes.
  </description>
  <maintainer email="maintainers@example.com">hdd_spindle_sim maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>ament_cmake_python</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>std_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>action_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- rosdep's key for the pip package mcap-ros2-support, which brings the pip package mcap with it -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- No rosdep key exists for these; install them with pip (versions as in setup.py):
       mcap (pip: mcap, comes with mcap-ros2-support), rerun (pip: rerun-sdk), pyuff (pip: pyuff),
       zstandard and lz4 (pip: zstandard, lz4; both come with mcap) -->
  <!-- design studies (study/): dask, distributed, SALib, pyarrow from pip (tools/setup.sh PY_DEPS);
       no rosdep key is relied on for them -->

  <test_depend>ament_cmake_pytest</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <!-- No rosdep key exists for these test dependencies; install them with pip: pyFRF -->

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
