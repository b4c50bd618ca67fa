<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lifespan_fea</name>
  <version>0.1.0</version>
  <description>Tool library, plane-stress FEA, rainflow counting, Miner's rule and RUL; the estimate_rul service.</description>
  <maintainer email="maintainers@lifespan-tools.invalid">Lifespan tools maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifespan_interfaces</exec_depend>
  <exec_depend>lifespan_tools</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-shapely</exec_depend>
  <!-- from pip (no rosdep keys): triangle, rainflow (tests) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
