<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sc_model</name>
  <version>0.1.0</version>
  <description>The pure model of the slider-crank drive (Lin, Lin, Chiu 1998): PM synchronous motor, inverter, slider-crank mechanism, their RK4 integration, the drive's protection, the step schedule and the metrics of a run (sc_model.metrics). No ROS; the per-step functions are compiled with numba.</description>
  <maintainer email="maintainers@slider-crank.example.org">slider-crank maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- The tests also take the plant's shipped parameters (sc_plant's config/plant.yaml): sc_plant depends on this
       package, so it is not declared here (a cycle for colcon); the workspace builds both. -->
  <test_depend>sc_interfaces</test_depend>  <!-- the fault codes are the messages' -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
