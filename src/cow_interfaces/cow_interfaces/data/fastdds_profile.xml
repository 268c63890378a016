<?xml version="1.0" encoding="UTF-8" ?>
<!-- cowsim's Fast DDS participant profile (loaded through FASTRTPS_DEFAULT_PROFILES_FILE and
     FASTDDS_DEFAULT_PROFILES_FILE unless the user set their own; see docs/topics.md).

     Discovery announcements and the reliable writers' heartbeat period change. With the
     default announcements (5 initial ones every 0.1 s, then one every 3 s) a participant that joins while others are busy starting is often
     discovered only at the next periodic announcement: measured on a 2-core machine, 4 of 5 node
     processes of a run became visible 3.9 s after launch instead of ~0.7 s. Announcing every
     0.5 s costs a few hundred bytes per second per participant on the loopback. Transports and
     the discovery range (ROS_AUTOMATIC_DISCOVERY_RANGE, ROS_STATIC_PEERS) are left to rmw; QoS
     set in code (history, depth, durability) overrides the profile's. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <!-- Reliable writers announce what they sent every 0.1 s instead of every 3 s, so a reader
       that lost samples (a burst overflowing its transport queue) asks for them again within
       0.1 s; measured: a full-speed replay of a run into the recorder lost 60-100 % of the
       small messages with the 3 s default (the player was gone before the repair). -->
  <data_writer profile_name="cowsim_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <participant profile_name="cowsim_participant" is_default_profile="true">
    <rtps>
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
