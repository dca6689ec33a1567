<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tow_runtime</name>
  <version>0.1.0</version>
  <description>Node runtime of tow-sil: the node base class and executor, the launcher's stdio protocol as typed messages, timing helpers (tick index, rate dividers, pacers), the YAML config engine, and the measurement / command types the sensor models and the autopilot share.</description>
  <maintainer email="dev@tow-sil.invalid">tow-sil developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>tow_msgs_py</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
