<?xml version="1.0" encoding="UTF-8" ?>
<!-- QoS of the TREP-R graph. Traffic never leaves the machine: shared memory and UDP on
     127.0.0.1 only (no built-in transports, so no multicast on other interfaces). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>trep_shm</transport_id>
        <type>SHM</type>
        <!-- Room for bursts (a recorder behind by a few ms): the defaults overflow and force repairs. -->
        <segment_size>8388608</segment_size>
        <port_queue_capacity>8192</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>trep_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="trep_participant" is_default_profile="true">
      <rtps>
        <!-- A new participant whose first discovery exchange is lost (measured here: 1 in 100 over
             shared memory, 1 in 8 over UDP) waits for the peer's next announcement: every 3 s by
             default, 0.5 s here (measured worst case 0.5 s instead of 2.9 s, UDP). -->
        <builtin>
          <discovery_config>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
          <!-- Discovery over UDP on 127.0.0.1, data over shared memory. Fast DDS 2.9.1's SHM
               listener never gets past a message whose sender's segment is already gone (the
               sender exited; fixed upstream later): a participant that joins while another leaves
               got the leaver's goodbye first and its discovery port went deaf. Ports unset: the
               well-known ones of the domain and participant. -->
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <metatrafficMulticastLocatorList>
            <locator><udpv4><address>239.255.0.1</address></udpv4></locator>
          </metatrafficMulticastLocatorList>
        </builtin>
        <userTransports>
          <transport_id>trep_shm</transport_id>
          <transport_id>trep_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <!-- State, command, diagnostics: every sample reaches every reader (lockstep relies on it);
         a full history blocks the writer (back-pressure) instead of dropping. Data-sharing is off:
         the SHM transport is as fast on these machines, and its segments are cleaned per port. -->
    <data_writer profile_name="stream_writer">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>5000</max_samples>
          <allocated_samples>200</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>10000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="stream_reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>5000</max_samples>
          <allocated_samples>200</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- An observer that must never slow the graph (the recorder with reliability: best_effort):
         a reliable writer does not wait for it, and it costs a fraction of a reliable reader. -->
    <data_reader profile_name="stream_reader_best_effort">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>5000</max_samples>
          <allocated_samples>200</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- The trajectory plan: published once, delivered to late joiners. -->
    <data_writer profile_name="latched_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_writer>
    <data_reader profile_name="latched_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
    <!-- trep/lifecycle's writer: latched, and asynchronous, so a status report never blocks its process on a dead reader's port. -->
    <data_writer profile_name="status_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <publishMode><kind>ASYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_writer>
    <!-- A latched topic with one writer per process (trep/lifecycle): every writer's newest sample, none overwritten before it is taken. -->
    <data_reader profile_name="status_reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
  </profiles>
</dds>
