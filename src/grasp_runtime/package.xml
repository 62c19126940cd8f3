<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grasp_runtime</name>
  <version>0.1.0</version>
  <description>How the processes of the visual grasping workspace run and stop: the main() of every node, and installed executables as child processes that are always stopped.</description>
  <maintainer email="grasp-maintainers@example.org">Visual Grasping Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
