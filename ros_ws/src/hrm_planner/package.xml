<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hrm_planner</name>
  <version>0.1.0</version>
  <description>Simulation notebook: the 7-DOF modified D-H model, the pre-selected minimum distance index and escape-velocity IK (Pinocchio + coal), and the planner node.</description>
  <maintainer email="hrm-ground-test@users.noreply.github.com">HRM ground test maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>hrm_msgs_py</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>hrm_console</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
