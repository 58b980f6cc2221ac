<?xml version="1.0" encoding="UTF-8" ?>
<!-- fast-discovery-server's participant for a split graph (-x this file; its -i/-l/-p set the
     rest): the same 3 s lease as deploy/qos_multihost.xml's participants, so that clients notice a
     stopped server within it and introduce themselves again to its restart. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <!-- UDP only, as the graph's (a killed server then leaves no shared-memory segment either). -->
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>trep_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="trep_discovery_server" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>trep_udp</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SERVER</discoveryProtocol>
            <leaseDuration><sec>3</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
