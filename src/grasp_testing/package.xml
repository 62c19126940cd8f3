<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grasp_testing</name>
  <version>0.1.0</version>
  <description>Test harness of the visual grasping workspace: in-process rclpy graphs and installed executables started as processes.</description>
  <maintainer email="grasp-maintainers@example.org">Visual Grasping Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>grasp_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>grasp_runtime</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-pytest</exec_depend>
  <!-- synthetic_images and sample_run: test images and a recorded run of known answers -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-rosbags</exec_depend>

  <test_depend>python3-pytest-timeout</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
