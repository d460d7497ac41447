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
     five here. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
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
