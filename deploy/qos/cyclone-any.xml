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
      <!-- A deeper unacknowledged window, faster heartbeats and acknowledgements
           without delay: the window is released only by acknowledgements
           (1.2-2x the byte rate of the defaults here). -->
      <Watermarks><WhcHigh>32MB</WhcHigh><WhcHighInit>16MB</WhcHighInit></Watermarks>
      <HeartbeatInterval min="1ms" minsched="2ms">10ms</HeartbeatInterval>
      <AckDelay>0ms</AckDelay>
    </Internal>
  </Domain>
</CycloneDDS>
