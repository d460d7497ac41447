<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sc_launch</name>
  <version>0.1.0</version>
  <description>The launcher of one run of the slider-crank drive (ros2 run sc_launch run_system, or sc_launch.run in Python): which node runs in which process, the subscriber counts derived from who listens, each node's checked parameters, the processes started and stopped, the managed drive brought up, the scripted MoveSlider goals sent, and the run's result.</description>
  <maintainer email="maintainers@slider-crank.example.org">slider-crank maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>sc_interfaces</exec_depend>
  <exec_depend>sc_runtime</exec_depend>
  <exec_depend>sc_model</exec_depend>
  <exec_depend>sc_plant</exec_depend>
  <exec_depend>sc_controller</exec_depend>
  <exec_depend>sc_system</exec_depend>
  <exec_depend>sc_bag</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
