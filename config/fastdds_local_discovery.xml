<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profiles for runs on one computer (the demo, the test suite, a bench): every
  participant re-announces itself every 0.25 s instead of every 3 s, and a reliable writer
  with samples not yet acknowledged asks for the acknowledgements every 0.1 s instead of
  every 3 s.

  Why: a participant that misses another's first announcements (both starting at the same
  time, a busy CPU) learns of it only at that one's next periodic announcement; the endpoints
  it created meanwhile (a node's publishers, made right after its participant) are then seen
  up to 3 s late, measured 2.2-2.5 s in 1 start of 4. At 0.25 s the wait is at most 0.25 s.
  The lease (how long a silent participant stays listed, 20 s) is Fast DDS's default.
  A writer waiting for its readers' acknowledgements (a bag player at the end of a bag, a
  publisher flushing before it exits) got them only with its next heartbeat, up to 3 s
  later; at 0.1 s the wait is at most 0.1 s. A writer whose samples are all acknowledged
  sends no periodic heartbeat, so an idle graph costs nothing more.

  Used through FASTRTPS_DEFAULT_PROFILES_FILE (Fast DDS 2.x, ROS 2 Jazzy) when the user has not
  set a profile file of their own (moto_sim_node/runtime/dds.py). On a network of many
  computers keep Fast DDS's defaults: announcements every 0.25 s from every participant are
  cheap on one host, not on a busy network.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="moto_sim_node_local_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>250000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="moto_sim_node_local_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
