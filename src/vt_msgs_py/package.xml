<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vt_msgs_py</name>
  <version>0.1.0</version>
  <description>Visible Touch messages without ROS: TaxelArray definition, Jazzy types (rosbags typestore), numpy converters and MCAP I/O in rosbag2 layout.</description>
  <maintainer email="maintainers@visible-touch.dev">Visible Touch maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>vt_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- From pip, not rosdep (no rosdep keys exist for them): rosbags, mcap and mcap-ros2-support, which
       bring zstandard and lz4 for the chunk compression, and isal for the chunk CRCs; see
       requirements/robot.txt. -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
