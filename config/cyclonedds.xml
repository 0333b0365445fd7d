<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS configuration of the repository: loopback only, always.
  Every calib-* process sets CYCLONEDDS_URI to this file unless the user has
  set CYCLONEDDS_URI; every test sets it explicitly (docs/dds.md).

  - the only interface is `lo`; multicast is off, so discovery is unicast to
    the single peer 127.0.0.1 (ParticipantIndex auto is required for that);
  - MaxAutoParticipantIndex 64: room for a test suite's many processes on one
    host (the default, 9, gives "Failed to find a free participant index");
  - shared memory (iceoryx, compiled into the Debian build) is off;
  - Discovery Tag ${CALIB_DDS_TAG}: participants discover each other only if
    their tags are equal. Unset (the default) means the empty tag. The tests
    set a tag per test process tree, so concurrent test runs on one host never
    see each other even on the same domain id.
-->
<CycloneDDS xmlns="https://cdds.io/config"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:schemaLocation="https://cdds.io/config https://raw.githubusercontent.com/eclipse-cyclonedds/cyclonedds/releases/0.10.x/etc/cyclonedds.xsd">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <DontRoute>true</DontRoute>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>64</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="127.0.0.1"/>
      </Peers>
      <Tag>${CALIB_DDS_TAG}</Tag>
    </Discovery>
    <SharedMemory>
      <Enable>false</Enable>
    </SharedMemory>
  </Domain>
</CycloneDDS>
