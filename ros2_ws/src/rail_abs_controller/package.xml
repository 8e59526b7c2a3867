<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rail_abs_controller</name>
  <version>0.1.0</version>
  <description>Wheel slide protection controllers for rail-abs: the paper's bang-bang ABS on the resultant creepage, a rule-based unit, and a host node that loads any controller plugin.</description>
  <maintainer email="dev@rail-abs.example.org">rail-abs developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rail_abs_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-setuptools</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
