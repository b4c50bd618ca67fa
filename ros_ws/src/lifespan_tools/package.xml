<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lifespan_tools</name>
  <version>0.1.0</version>
  <description>The tool library (tool files, materials, validation), the load-history type with its message conversions, atomic file writes, node guards, parameter tables, and every node's main (rclpy in base_node only).</description>
  <maintainer email="maintainers@lifespan-tools.invalid">Lifespan tools maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>lifespan_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-shapely</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
