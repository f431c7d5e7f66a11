<?xml version="1.0" encoding="UTF-8" ?>
<!-- DDS on this machine only (auv_domp/runtime/dds.py): the participants' UDP transport listens on
     127.0.0.1, so the locators they announce are loopback ones. rmw_fastrtps adds its own
     shared-memory transport (and, for ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, a UDP transport
     whose send sockets it opens on every interface; it sends to 127.0.0.1 only). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>loopback_udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="auv_domp_loopback" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>loopback_udp</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
