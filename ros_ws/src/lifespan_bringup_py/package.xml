<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lifespan_bringup_py</name>
  <version>0.1.0</version>
  <description>Orchestration of the node graph from a YAML config, the hardware trial runner and the experiment commands.</description>
  <maintainer email="maintainers@lifespan-tools.invalid">Lifespan tools maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>lifespan_interfaces</exec_depend>
  <exec_depend>lifespan_tools</exec_depend>
  <exec_depend>lifespan_fea</exec_depend>
  <exec_depend>lifespan_sim</exec_depend>
  <exec_depend>lifespan_policy</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <!-- the integration tests (top-level tests/) and the lint they run -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>geometry_msgs</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>visualization_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
