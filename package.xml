<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>barrel_ros</name>
  <version>0.1.0</version>
  <description>
    Emulator and observer-based sliding-mode control suite for the electro-hydraulic barrel servo
    rig of Zou (IEEE Access 8, 2020): plant emulator, nonlinear ESO, SMC and PIVF controllers,
    trajectory generator, MCAP recording and bag analysis.
  </description>
  <maintainer email="barrel-ros@example.com">barrel_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>rosgraph_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>rcl_interfaces</depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- numba, rosbags and mcap are not in rosdep: pip install -r requirements.txt (see README). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
