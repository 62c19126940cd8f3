<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grasp_vision_snakes</name>
  <version>0.1.0</version>
  <description>Active contours (snakes) that track gripper fingers and objects in camera images, and the contact distances between them.</description>
  <maintainer email="grasp-maintainers@example.org">Visual Grasping Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>grasp_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>grasp_runtime</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- the greedy fit's compiled kernel; without it the fit runs on numpy (greedy_backend) -->
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- track_bag reads and writes bags with grasp_bags -->
  <exec_depend>grasp_bags</exec_depend>

  <test_depend>builtin_interfaces</test_depend>
  <test_depend>grasp_testing</test_depend>
  <!-- the compiled greedy fit is tested on the simulator's frames -->
  <test_depend>fma_sim_camera</test_depend>
  <test_depend>python3-skimage</test_depend>
  <test_depend>python3-mcap</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
