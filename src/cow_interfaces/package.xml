<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>cow_interfaces</name>
  <version>0.1.0</version>
  <description>cowsim contract: topic names, array layouts, protocol version, QoS, encode/decode and checks.</description>
  <maintainer email="cowsim@example.org">cowsim developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
