<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vt_dataset</name>
  <version>0.1.0</version>
  <description>Dataset tools: demonstration recording, post-hoc overlay export to LeRobot v2.1 / npz, demonstration acceptance, task statistics and sensor characterization.</description>
  <maintainer email="maintainers@visible-touch.dev">Visible Touch maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>vt_msgs</exec_depend>
  <exec_depend>vt_msgs_py</exec_depend>
  <exec_depend>vt_runtime</exec_depend>
  <exec_depend>vt_overlay</exec_depend>
  <exec_depend>vt_policy_bridge</exec_depend>
  <exec_depend>vt_sensor_driver</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- no rosdep keys, installed with pip (requirements/numpy2.txt): pyarrow, imageio-ffmpeg (bundles ffmpeg with libx264) -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
