<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the rail-abs graph (Fast DDS 2.14, ROS 2 Jazzy). The runner sets
  FASTRTPS_DEFAULT_PROFILES_FILE to this file unless it is set already; for `ros2 run`, export it
  yourself (README, "ROS 2 nodes"). It changes no ROS QoS: reliability, history and depth still
  come from the nodes.

  Reliable writer times, for a graph in which every topic gets a message per step:
  - nackSupressionDuration 10 ms (Fast DDS default 0). After each sample sent to a reader, the
    writer arms a timer that lets it ignore that reader's NACKs for this long. At 0 the timer
    fires at once, and the event thread wakes, and preempts the node, once per sample and
    reader: about ten times per lock-step step in the plant. Armed for 10 ms, it fires about
    once per ten steps (docs/benchmarks.md).
  - heartbeatPeriod 100 ms (default 3 s). A NACK ignored in those 10 ms is sent again after the
    next heartbeat, so a lost sample is repaired within about 0.1 s instead of 3 s.

  Participant discovery, for nodes started one after another (docs/controllers.md, "Running
  one"): 20 initial announcements 100 ms apart (default 5) and one every 0.5 s after them
  (default 3 s). With the defaults, a participant that missed another's first announcements
  found it only at its next one, up to 3 s later: the plant had by then waited its 2 s for the
  first command and run on without the controller.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="rail_abs_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          <initialAnnouncements>
            <count>20</count>
            <period><sec>0</sec><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="rail_abs_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      <nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
