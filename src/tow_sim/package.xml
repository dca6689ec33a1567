<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tow_sim</name>
  <version>0.1.0</version>
  <description>Towed flight vehicle SIL plant: tug, reel, lumped-mass cable, 6-DOF towed vehicle, sensors, headless runner, launcher and the tow-sil CLI.</description>
  <maintainer email="dev@tow-sil.invalid">tow-sil developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>tow_msgs_py</exec_depend>
  <exec_depend>tow_runtime</exec_depend>
  <exec_depend>tow_autopilot</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
