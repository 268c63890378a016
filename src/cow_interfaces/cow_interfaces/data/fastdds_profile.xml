<?xml version="1.0" encoding="UTF-8" ?>
<!-- cowsim's Fast DDS participant profile (loaded through FASTRTPS_DEFAULT_PROFILES_FILE and
     FASTDDS_DEFAULT_PROFILES_FILE unless the user set their own; see docs/topics.md).

     Only the discovery announcements change. With the defaults (5 initial announcements every
     0.1 s, then one every 3 s) a participant that joins while others are busy starting is often
     discovered only at the next periodic announcement: measured on a 2-core machine, 4 of 5 node
     processes of a run became visible 3.9 s after launch instead of ~0.7 s. Announcing every
     0.5 s costs a few hundred bytes per second per participant on the loopback. Transports and
     the discovery range (ROS_AUTOMATIC_DISCOVERY_RANGE, ROS_STATIC_PEERS) are left to rmw. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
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
