<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cow_studies</name>
  <version>0.1.0</version>
  <description>Studies built on the cowsim Python API: progressive-stenosis sweeps, autoregulation curves, the reproduction of the paper with its report, benchmarks.</description>
  <maintainer email="cowsim@example.org">cowsim developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>cow_coordinator</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
