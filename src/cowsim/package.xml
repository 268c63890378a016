<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cowsim</name>
  <version>0.1.0</version>
  <description>The cowsim Python API (a thin package over the cow_* packages): load_scenario, simulate returning a Result of pandas tables, sweep, autoregulation_curve.</description>
  <maintainer email="cowsim@example.org">cowsim developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>cow_coordinator</exec_depend>
  <exec_depend>cow_studies</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
