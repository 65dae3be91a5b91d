<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS configuration for vlp on a building network (/etc/vlp/cyclonedds.xml).
     One file for every vlp host of the deployment: edit the two marked places, then copy
     it unchanged to each host. Never used by a test against a real interface: tests use
     tools/cyclonedds-loopback.xml, and tests/integration/test_multihost.sh fills this
     template in for namespaces of its own.

     1. The network, not an interface name: the NetworkInterface address below is the
        vlp subnet with its host part zero, which selects on each host the interface
        holding an address in that subnet, whatever it is called (eth0, enp3s0, a VLAN
        interface). Or give the host's own address, and keep one file per host.
     2. Peers: every vlp host's address (or DNS name), this host included. Discovery is
        unicast to these, so it works where multicast is blocked (most buildings), and no
        traffic of vlp reaches a host that is not listed. A host added later must be added
        to every host's list.

     Multicast is off. Where the network allows it and hosts should find each other
     without a peer list, set multicast="true" and <AllowMulticast>spdp</AllowMulticast>
     (multicast for participant discovery only, data stays unicast) and keep
     <MulticastTimeToLive>1</MulticastTimeToLive> so announcements stay on the segment.

     DDS Security: append a participant's security.xml from tools/make-pki, e.g.
       CYCLONEDDS_URI=file:///etc/vlp/cyclonedds.xml,file:///etc/vlp/security/vlp-demod/security.xml
     (docs/security.md). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <!-- 1. The vlp subnet, host part zero (here 192.0.2.0/24, a documentation range). -->
        <NetworkInterface address="192.0.2.0" multicast="false"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <!-- Unicast discovery probes the port of every participant index up to the maximum
           on every peer: 30 participants per host is room for a receiver host with a
           dozen vlp-acquire instances plus tools. -->
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
      <Peers>
        <!-- 2. Every vlp host. -->
        <Peer address="192.0.2.10"/>
        <Peer address="192.0.2.11"/>
        <Peer address="192.0.2.12"/>
      </Peers>
      <!-- A remote participant silent for this long is considered gone (its readers and
           writers unmatched, reliable data for it dropped). Link cuts shorter than this
           cost only the best-effort samples sent during the cut; longer ones also a new
           discovery once the link is back. -->
      <LeaseDuration>10s</LeaseDuration>
    </Discovery>
    <Internal>
      <!-- Sample blocks are ~1 KiB at 64/s per receiver: a larger socket buffer absorbs
           scheduling hiccups of vlp-demod without best-effort loss. Asked for, not
           required: the kernel caps it at net.core.rmem_max (Debian: 208 KiB), so raise
           that on the server hosts (sysctl net.core.rmem_max=4194304). -->
      <SocketReceiveBufferSize max="4MB"/>
      <!-- A host with many participants on few cores (70 on 2 cores, README "Frames lost
           at start-up"): discovery's heartbeats to every peer flood it while they all
           start, and vlp-demod can lose sample blocks then. Heartbeats at 250 ms instead
           of 100 ms (min 5 ms, minsched 20 ms) cut that storm; lost reliable samples are
           then repaired a little later:
      <HeartbeatInterval min="100ms" minsched="250ms">250ms</HeartbeatInterval> -->
    </Internal>
  </Domain>
</CycloneDDS>
