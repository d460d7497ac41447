<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS defaults of the slider-crank nodes (sc_runtime.process.use_middleware_profile sets
     FASTRTPS_DEFAULT_PROFILES_FILE to this file unless it is set already).
     heartbeatPeriod: a reliable writer announces what it has sent every 50 ms instead of Fast DDS's
     default 3 s, so readers acknowledge (and ask again for anything lost) within ~50 ms. A node waits
     for those acknowledgements before it exits (a sample still in flight to another process is lost
     with its writer): with the default that wait took 1-3 s per process.
     leaseAnnouncement: a participant announces itself every 0.5 s instead of every 3 s. One that missed
     another's initial announcements (five in the first 0.5 s of its life) discovered it only at the next:
     a 1 s composed run waited up to 3 s at its end for the launcher's report subscription, about one run in
     five here.
     log: Fast DDS's own messages (its errors, e.g. a shared-memory port another process holds, after which it
     takes another) go to stderr, beside the ROS log, instead of Fast DDS's default stdout: a tool's stdout is its
     answer alone (launch_scripts/lifecycle.py get prints the state and nothing else). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
<profiles>
  <participant profile_name="sc_default_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="sc_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
<log>
  <use_default>FALSE</use_default>
  <consumer>
    <class>StdoutErrConsumer</class>
    <property><name>stderr_threshold</name><value>Log::Kind::Info</value></property>
  </consumer>
</log>
</dds>
