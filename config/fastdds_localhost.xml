<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of ARTFORMS-ROS for a single machine: every participant talks over shared
  memory and UDP on the loopback interface only, so no socket is bound to 0.0.0.0 or to an
  external address and nothing on the network can reach (or see) the nodes.

  Used by `artforms run`, the launch file and (through FASTDDS_DEFAULT_PROFILES_FILE) any node
  started from a shell that sets it; see README "Security". Discovery stays as the environment
  says (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, ROS_DOMAIN_ID).

  For several machines do NOT use this file: set ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (or
  ROS_STATIC_PEERS) and the nodes use none; to keep the traffic on one network, copy this file,
  add that interface's address to the allowlist below and point FASTDDS_DEFAULT_PROFILES_FILE
  (Fast DDS 2.x: FASTRTPS_DEFAULT_PROFILES_FILE) at the copy on every machine.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>artforms_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>artforms_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaces>
          <allowlist>
            <interface name="127.0.0.1" netmask_filter="OFF"/>
          </allowlist>
        </interfaces>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="artforms_localhost" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>artforms_shm</transport_id>
          <transport_id>artforms_udp_loopback</transport_id>
        </userTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
