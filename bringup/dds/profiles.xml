<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS (2.9) participant profiles for modslam processes (modslamd, modslam_play, modslam_record,
  modslam_echo): pass with `--dds-profile bringup/dds/profiles.xml [--dds-participant-profile NAME]`.
  Every process of one deployment should use the same profile. docs/topics.md describes the topics.

  modslam_shm (default): shared memory sized for camera frames, plus UDPv4 for other hosts. The stock
    512 KiB segment is smaller than one 640x480 RGB-D frame (1.5 MB) and drops them; 16 MiB holds several
    frames in flight per reader, and 4 MiB messages carry a frame without fragmenting it.
  modslam_udp_loopback: UDPv4 on 127.0.0.1 only (no shared memory, nothing leaves the host), e.g. for
    containers without a shared /dev/shm. Socket buffers of 4 MiB (the usual net.core.rmem_max; raise it
    and these to carry 30 Hz RGB-D without loss over UDP).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>modslam_shm_frames</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
        <maxMessageSize>4194304</maxMessageSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>modslam_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>modslam_udp_loopback</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="modslam_shm" is_default_profile="true">
      <rtps>
        <name>modslam</name>
        <userTransports>
          <transport_id>modslam_shm_frames</transport_id>
          <transport_id>modslam_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <participant profile_name="modslam_udp_loopback">
      <rtps>
        <name>modslam</name>
        <userTransports>
          <transport_id>modslam_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
