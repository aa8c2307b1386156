<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>chaski_ros</name>
  <version>0.0.0</version>
  <description>Chaski dispatcher nodes: one rclpy node per arm over DDS (not built yet)</description>
  <maintainer email="chaski@example.invalid">Chaski team</maintainer>
  <license>MIT</license>
  <exec_depend>chaski_core</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
