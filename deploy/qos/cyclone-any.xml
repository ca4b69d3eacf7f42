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
      <Watermarks><WhcHigh>4MB</WhcHigh></Watermarks>
    </Internal>
  </Domain>
</CycloneDDS>
