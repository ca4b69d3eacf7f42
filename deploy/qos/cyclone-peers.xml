<?xml version="1.0" encoding="UTF-8" ?>
<!-- Cyclone DDS domain settings for networks without multicast (--network peers=...):
     Cyclone picks the interface, discovery by unicast to the listed hosts' first 32
     participants (as fastdds.xml's hipode_peers). The backend puts one <Peer> per
     host in place of the peers placeholder. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <AllowMulticast>false</AllowMulticast>
      <!-- Messages fit one Ethernet frame (as fastdds.xml's hipode_udp_peers): an
           IP-fragmented datagram is lost with any of its fragments on lossy links. -->
      <MaxMessageSize>1400B</MaxMessageSize>
      <FragmentSize>1300B</FragmentSize>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>
      <Peers>${peers}</Peers>
      <!-- Lossy links: announce every 2 s, keep a peer 30 s without news (as
           fastdds.xml's hipode_peers, which says why). -->
      <SPDPInterval>2s</SPDPInterval>
      <LeaseDuration>30s</LeaseDuration>
    </Discovery>
    <Internal>
      <SocketReceiveBufferSize min="default" max="4MB"/>
      <!-- As cyclone-any.xml. -->
      <Watermarks><WhcHigh>32MB</WhcHigh><WhcHighInit>16MB</WhcHighInit></Watermarks>
      <HeartbeatInterval min="1ms" minsched="2ms">10ms</HeartbeatInterval>
      <AckDelay>0ms</AckDelay>
    </Internal>
  </Domain>
</CycloneDDS>
