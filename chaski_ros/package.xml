<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>chaski_ros</name>
  <version>0.1.0</version>
  <description>Chaski over ROS 2: one managed dispatcher node per agent, robots behind an action, chaski launch</description>
  <maintainer email="chaski@example.invalid">Chaski team</maintainer>
  <license>MIT</license>
  <exec_depend>chaski_core</exec_depend>
  <exec_depend>chaski_msgs_py</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
