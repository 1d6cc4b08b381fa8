<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mission_planner</name>
  <version>0.1.0</version>
  <description>Learned multi-robot task allocation planner: batched Q-learning, policies, evaluation, plots, the planner node, the one-process mission stack and the mission-planner CLI.</description>
  <maintainer email="maintainer@example.com">Mission Planner Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>mission_common</exec_depend>
  <!-- only the one-process mission runner and the launch file start these two -->
  <exec_depend>task_server</exec_depend>
  <exec_depend>agent_sim</exec_depend>
  <!-- only for mission -p dashboard:=true and the launch file's dashboard:=true -->
  <exec_depend>mission_dashboard</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- goals as Nav2's NavigateToPose action (node/navigate_action.py; goal_pose without it) -->
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>nav2_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- only with the launch file's rviz:=true -->
  <exec_depend>rviz2</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- linear_sum_assignment of the hungarian peer -->
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- gymnasium has no rosdep key; the Gymnasium env (mission_planner.learning.env) is optional. -->

  <!-- the package checks use these where installed, else ruff (test/test_flake8.py) -->
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>builtin_interfaces</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
