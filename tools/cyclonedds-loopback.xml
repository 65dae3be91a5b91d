<?xml version="1.0" encoding="UTF-8"?>
<!-- Loopback-only Cyclone DDS configuration for every test, demo and benchmark on
     development and CI machines: no multicast, unicast discovery to 127.0.0.1 only.
     Building-network configurations live in deploy/ and are never used by a test.
     Up to 100 participants on a host (tools/bench-pipeline and tools/soak at 32
     receivers run 36 and 38);
     index 100 still keeps every port inside its domain's range of 250. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="127.0.0.1" multicast="false"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
    <Internal>
      <!-- As in deploy/config/cyclonedds.xml: sample blocks are best-effort, and a larger
           socket buffer absorbs vlp-demod's scheduling hiccups on a loaded machine
           (tools/soak: 67 processes on 2 cores) instead of losing blocks. Capped by
           net.core.rmem_max. -->
      <SocketReceiveBufferSize max="4MB"/>
    </Internal>
  </Domain>
</CycloneDDS>
