<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grasp_runtime</name>
  <version>0.1.0</version>
  <description>How the processes of the visual grasping workspace run: the main() of every node, installed executables as child processes that are always stopped, the parameter layer every node declares its parameters with, the QoS profiles and command-line argument helpers.</description>
  <maintainer email="grasp-maintainers@example.org">Visual Grasping Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>grasp_common</exec_depend>
  <!-- bounded_polygons: PolygonStamped subscriptions that drop oversize polygons unread -->
  <exec_depend>geometry_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>builtin_interfaces</test_depend>
  <test_depend>python3-numpy</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>std_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
