<?xml version="1.0" encoding="UTF-8" ?>
<!-- Cyclone DDS domain settings across machines: Cyclone picks the interface,
     multicast discovery (as fastdds.xml's hipode_any). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Internal>
      <SocketReceiveBufferSize min="default" max="4MB"/>
      <!-- A deeper unacknowledged window and faster heartbeats (so faster
           acknowledgements): 1.2-1.4x the byte rate towards Fast DDS readers. -->
      <Watermarks><WhcHigh>32MB</WhcHigh><WhcHighInit>16MB</WhcHighInit></Watermarks>
      <HeartbeatInterval min="1ms" minsched="2ms">10ms</HeartbeatInterval>
    </Internal>
  </Domain>
</CycloneDDS>
