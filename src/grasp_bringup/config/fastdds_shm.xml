<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for camera frames (see docs/dds.md).

  Fast DDS's default shared-memory segment (512 KB) is smaller than one 640x480 rgb8 frame
  (900 KB), so without this profile frames travel as UDP fragments and a best-effort
  subscriber loses most of them. This profile gives the shared-memory transport a 16 MB
  segment and keeps a UDPv4 transport bound to loopback for discovery and for processes that
  cannot share memory.

  Multi-host robots: remove the interfaceWhiteList block so that UDP reaches other machines.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>grasp_shm</transport_id>
      <type>SHM</type>
      <segment_size>16777216</segment_size>
      <maxMessageSize>16777216</maxMessageSize>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>grasp_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="grasp_default_participant" is_default_profile="true">
    <rtps>
      <useBuiltinTransports>false</useBuiltinTransports>
      <userTransports>
        <transport_id>grasp_shm</transport_id>
        <transport_id>grasp_udp_loopback</transport_id>
      </userTransports>
    </rtps>
  </participant>
</profiles>
