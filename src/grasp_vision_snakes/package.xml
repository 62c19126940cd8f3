<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grasp_vision_snakes</name>
  <version>0.1.0</version>
  <description>Active contours (snakes) that track gripper fingers and objects in camera images, and the contact distances between them.</description>
  <maintainer email="grasp-maintainers@example.org">Visual Grasping Maintainers</maintainer>
  <license>Apache-2.0</license>


  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
