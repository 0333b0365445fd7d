<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS configuration of a two-host rig (docs/rig.md): the rig's own
  interface and a unicast peer list, both given by the environment, so that no
  process ever picks an interface by itself.

    CALIB_RIG_INTERFACE  the one interface the rig's traffic uses (required)
    CALIB_RIG_SELF       this host's address on it (a peer too: processes on
                         the same host find each other through it; required)
    CALIB_RIG_PEER       the other host's address (required)
    CALIB_DDS_TAG        discovery tag, as in cyclonedds.xml (optional)

  A variable left unset stops the process at start with Cyclone's message
  naming it. Multicast stays off; discovery is unicast to exactly the two
  addresses above (ParticipantIndex auto, as in cyclonedds.xml).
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
