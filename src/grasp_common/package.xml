<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grasp_common</name>
  <version>0.1.0</version>
  <description>What every package of the visual grasping workspace shares, with no ROS in it: polygon geometry and the collision distance, chamber names, contact pair names, stamps, the QoS contract, the DDS environment and domain reservation.</description>
  <maintainer email="grasp-maintainers@example.org">Visual Grasping Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <!-- domain_coordinator reserves a free ROS_DOMAIN_ID (imported only when reserving). -->
  <exec_depend>domain_coordinator</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
