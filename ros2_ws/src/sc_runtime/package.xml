<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sc_runtime</name>
  <version>0.1.0</version>
  <description>The runtime of the slider-crank nodes: the component base class, the executor that drives every node of a process (hot subscriptions, lock-step waits, real-time pacing, services), the lock-step protocol, QoS, the CDR codec of the hot messages, the writer filter, run reports and fault channels, the component container.</description>
  <maintainer email="maintainers@slider-crank.example.org">slider-crank maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl</exec_depend>
  <exec_depend>rcutils</exec_depend>
  <exec_depend>sc_interfaces</exec_depend>
  <exec_depend>sc_model</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>sensor_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
