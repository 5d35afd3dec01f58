<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vt_sim</name>
  <version>0.1.0</version>
  <description>The simulated Visible Touch rig in MuJoCo: xArm7, gripper, tactile pads, cameras and an object, the embedded default of the demo.</description>
  <maintainer email="maintainers@visible-touch.dev">Visible Touch maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>vt_msgs</exec_depend>
  <exec_depend>vt_msgs_py</exec_depend>
  <exec_depend>vt_runtime</exec_depend>
  <exec_depend>vt_sensor_driver</exec_depend>
  <exec_depend>vt_overlay</exec_depend>
  <exec_depend>vt_policy_bridge</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-imageio</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- MuJoCo (mujoco, PyPI) and imageio-ffmpeg have no rosdep keys: pip install them (requirements/numpy2.txt). -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
