<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile for a graph split over several hosts (robot and workstation; see
  docs/deployment.md and docs/dds.md). Chosen with GRASP_DDS_PROFILE=multi_host (tools/env.sh,
  the Makefile, demo, launch file and tests), or by pointing FASTRTPS_DEFAULT_PROFILES_FILE at
  this file on a ROS 2 install.

  * Shared memory between the processes of one host, with the 16 MB segment of the single-host
    profile (fastdds_shm.xml): a 640x480 rgb8 frame (900 KB) does not fit Fast DDS's default
    512 KB segment.
  * UDPv4 between hosts, on every interface: no interfaceWhiteList (the single-host profile
    keeps UDP on 127.0.0.1). To keep DDS off an interface, list the ones to use in an
    interfaceWhiteList of the UDP transport (the robot network's address, and 127.0.0.1).
  * Socket buffers of 4 MB, about four raw frames: a frame leaves in one burst of 15 UDP
    datagrams of 64 KB (about 630 IP fragments at an MTU of 1500), and the default buffer
    (usually 208 KB, net.core.rmem_default) overflows at the first one, losing the frame. Linux
    caps the value at net.core.rmem_max / wmem_max without an error: raise those on both
    hosts (sysctl -w net.core.rmem_max=4194304 net.core.wmem_max=4194304).
  * maxInitialPeersRange 16: with ROS_STATIC_PEERS, Fast DDS sends its discovery announcements
    to the ports of the first N participants of each peer host (4 by default). Every process
    is a participant, and the workstation runs at least four (tracker, contact monitor,
    supervisor, a tool): 16 leaves room.

  Discovery (which hosts are found) is not in this file: ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
  and ROS_STATIC_PEERS with the other host say it; nor are the host settings that frames
  across a network need (net.core.rmem_max / wmem_max, net.ipv4.ipfrag_time): see
  docs/deployment.md.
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
      <transport_id>grasp_udp</transport_id>
      <type>UDPv4</type>
      <sendBufferSize>4194304</sendBufferSize>
      <receiveBufferSize>4194304</receiveBufferSize>
      <maxInitialPeersRange>16</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="grasp_multihost_participant" is_default_profile="true">
    <rtps>
      <useBuiltinTransports>false</useBuiltinTransports>
      <userTransports>
        <transport_id>grasp_shm</transport_id>
        <transport_id>grasp_udp</transport_id>
      </userTransports>
    </rtps>
  </participant>
</profiles>
