<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grasp_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the visual grasping graph: the launch file, the demo, the configs and the shared Fast DDS profile, and the run reports (report, figures, plots).</description>
  <maintainer email="grasp-maintainers@example.org">Visual Grasping Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>grasp_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>grasp_runtime</exec_depend>
  <exec_depend>grasp_vision_snakes</exec_depend>
  <exec_depend>grasp_bags</exec_depend>
  <exec_depend>python3-rosbags</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>fma_sim_camera</exec_depend>
  <exec_depend>fma_gripper_driver</exec_depend>
  <exec_depend>grasp_supervisor</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- report: its ffmpeg binary encodes debug.mp4 as H.264 (PyPI imageio-ffmpeg, pinned in
       requirements.txt). Optional at run time: without it (nor an ffmpeg on PATH) the report
       is written without the video and says so. -->
  <exec_depend>python3-imageio-ffmpeg</exec_depend>
  <!-- the two-host test bed (two_hosts/, bench/two_hosts.py): network namespaces and veth
       pairs are made with iproute2's ip (as root); nothing else needs it. -->
  <exec_depend>iproute2</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <test_depend>ament_index_python</test_depend>
  <test_depend>grasp_testing</test_depend>
  <test_depend>python3-catkin-pkg</test_depend>
  <test_depend>python3-numpy</test_depend>
  <test_depend>python3-opencv</test_depend>
  <test_depend>python3-imageio-ffmpeg</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>rcl_interfaces</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
