<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sc_study</name>
  <version>0.1.0</version>
  <description>Robustness studies of the slider-crank drive: many scenarios of the closed loop advanced together (compiled, in parallel) with the same model and law functions as the nodes, their metrics and reports.</description>
  <maintainer email="maintainers@slider-crank.example.org">slider-crank maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>sc_model</exec_depend>
  <exec_depend>sc_plant</exec_depend>
  <exec_depend>sc_controller</exec_depend>
  <exec_depend>sc_system</exec_depend>
  <exec_depend>sc_runtime</exec_depend>
  <exec_depend>sc_launch</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
