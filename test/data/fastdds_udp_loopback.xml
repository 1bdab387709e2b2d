<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile of a test's node process that the test SIGKILLs
  (ros_helpers.udp_loopback_env): UDPv4 on 127.0.0.1 alone, no shared memory, no
  multicast; 127.0.0.1 is its initial peer (32 participant ids, as rmw_fastrtps gives
  the others). Read by Fast DDS 2.14 (Jazzy) and 3.2 (Kilted) with
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, where rmw_fastrtps leaves the
  transports to this profile.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="udp_loopback" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
