<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>chaski_core</name>
  <version>0.1.0</version>
  <description>Chaski core algorithms (no ROS): plan model, STN engine, ICA-MAP, component-STN baseline, dispatcher.</description>
  <maintainer email="chaski@example.invalid">Chaski team</maintainer>
  <license>MIT</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
