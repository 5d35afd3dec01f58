<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vt_pad_mold</name>
  <version>0.1.0</version>
  <description>Parametric CAD-to-mold pipeline for the magnetic tactile pad: casting molds, PCB spacer, preview and casting sheet from the rig file's sensor layout.</description>
  <maintainer email="maintainers@visible-touch.dev">Visible Touch maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>vt_msgs_py</exec_depend>
  <exec_depend>vt_overlay</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- optional extra 'cad', no rosdep keys, installed with pip (requirements/numpy2.txt): manifold3d, trimesh.
       A workstation tool: nothing here runs on the robot. -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
