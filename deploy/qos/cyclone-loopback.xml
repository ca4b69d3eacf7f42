<?xml version="1.0" encoding="UTF-8" ?>
<!-- Cyclone DDS domain settings for one host: loopback only, unicast
     discovery of up to 32 participants (as fastdds.xml's maxInitialPeersRange). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>
      <Peers><Peer address="127.0.0.1"/></Peers>
    </Discovery>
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
