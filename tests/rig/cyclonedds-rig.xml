<?xml version="1.0" encoding="UTF-8"?>
<!--
  calib:network-namespace-only
  The Cyclone DDS profile of the two-host rig TEST (tests/rig/two_host.sh,
  docs/rig.md). It names a non-loopback interface, so it may only be used
  inside the network namespaces that test makes itself (a veth pair with
  addresses it picks), never on this machine's interfaces: every calib-*
  program refuses it (the mark above) in the machine's own network namespace,
  and it is not installed.

    CALIB_RIG_INTERFACE  the test's veth end (required)
    CALIB_RIG_SELF       this namespace's address on it (a peer too; required)
    CALIB_RIG_PEER       the other namespace's address (required)
    CALIB_DDS_TAG        discovery tag, as in config/cyclonedds.xml (optional)

  Multicast stays off; discovery is unicast to exactly the two addresses above.
-->
<CycloneDDS xmlns="https://cdds.io/config"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:schemaLocation="https://cdds.io/config https://raw.githubusercontent.com/eclipse-cyclonedds/cyclonedds/releases/0.10.x/etc/cyclonedds.xsd">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="${CALIB_RIG_INTERFACE:?set CALIB_RIG_INTERFACE to the rig's interface}"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <DontRoute>true</DontRoute>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>64</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="${CALIB_RIG_SELF:?set CALIB_RIG_SELF to this host's rig address}"/>
        <Peer Address="${CALIB_RIG_PEER:?set CALIB_RIG_PEER to the other host's rig address}"/>
      </Peers>
      <Tag>${CALIB_DDS_TAG}</Tag>
    </Discovery>
    <SharedMemory>
      <Enable>false</Enable>
    </SharedMemory>
  </Domain>
</CycloneDDS>
