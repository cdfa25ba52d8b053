<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hrm_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the whole HRM ground test node graph as separate processes, and the simulated clock.</description>
  <maintainer email="hrm-ground-test@users.noreply.github.com">HRM ground test maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>hrm_msgs_py</exec_depend>
  <!-- the nodes of the graph it brings up (`ros2 run`) -->
  <exec_depend>hrm_joint_sim</exec_depend>
  <exec_depend>hrm_ground_inspection</exec_depend>
  <exec_depend>hrm_planner</exec_depend>
  <exec_depend>hrm_console</exec_depend>
  <exec_depend>hrm_vr</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
