<?xml version="1.0" encoding="UTF-8" ?>
<!-- cowsim's Fast DDS participant profile for runs across hosts (discovery "subnet"): the
     settings of fastdds_profile.xml (see there for why) with Fast DDS's own UDPv4 transport
     on every interface instead of the loopback, and no shared-memory transport; rmw's SUBNET
     range adds multicast discovery and ROS_STATIC_PEERS. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="cowsim_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <participant profile_name="cowsim_participant" is_default_profile="true">
    <rtps>
      <builtinTransports>UDPv4</builtinTransports>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>10</count>
            <period><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
