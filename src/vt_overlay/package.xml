<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vt_overlay</name>
  <version>0.1.0</version>
  <description>Projects per-taxel contact readings into camera images as arrows (every Visible Touch variant) with Pinocchio forward kinematics.</description>
  <maintainer email="maintainers@visible-touch.dev">Visible Touch maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>vt_msgs</exec_depend>
  <exec_depend>vt_msgs_py</exec_depend>
  <exec_depend>vt_runtime</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- From pip (requirements/robot.txt): numba (with its llvmlite), which compiles the per-frame
       arithmetic (vt_overlay/kernels.py). Ubuntu's python3-numba is older than the tested pin. -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
