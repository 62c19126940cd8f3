<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grasp_bags</name>
  <version>0.1.0</version>
  <description>rosbag2 bags without ros2cli: a reader for whatever bags users bring (MCAP, sqlite3, cut off, without metadata), a writer of rosbag2 MCAP directories, QoS in bags, and the bag_play and bag_record executables.</description>
  <maintainer email="grasp-maintainers@example.org">Visual Grasping Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>grasp_common</exec_depend>
  <exec_depend>grasp_runtime</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-rosbags</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>grasp_testing</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-numpy</test_depend>
  <test_depend>python3-mcap-ros2-support</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>std_msgs</test_depend>
  <test_depend>geometry_msgs</test_depend>
  <test_depend>diagnostic_msgs</test_depend>
  <test_depend>python3-opencv</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
