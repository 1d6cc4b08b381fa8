<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mission_dashboard</name>
  <version>0.1.0</version>
  <description>The operator's web dashboard for learned multi-robot task allocation: the live mission (map, robots, tasks, allocations, explanations, forecast) in a browser, and the operator's commands (cancel, pin, release, forbid, allow, priority, add task) over the stack's topics.</description>
  <maintainer email="maintainer@example.com">Mission Planner Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>mission_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-aiohttp</exec_depend>

  <!-- the package checks use these where installed, else ruff (test/test_flake8.py) -->
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
