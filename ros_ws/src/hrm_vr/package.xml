<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hrm_vr</name>
  <version>0.1.0</version>
  <description>The simulation notebook's VR: the end camera, the wireframe overlay of the virtual model at the target state, the live 3-D viewer (meshcat) and the machine-vision baseline (OpenCV mark detection and PnP).</description>
  <maintainer email="hrm-ground-test@users.noreply.github.com">HRM ground test maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>hrm_msgs_py</exec_depend>
  <exec_depend>hrm_planner</exec_depend>
  <exec_depend>python3-opencv</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
