"""The DDS facts that must be known before cyclonedds is imported: the loopback configuration and the
domain ids (runtime/link/dds.py re-exports both; tests/conftest.py sets CYCLONEDDS_URI from here
before any test imports cyclonedds).

Discovery: by default Cyclone DDS multicasts on every interface. ``LOOPBACK_CONFIG`` keeps it on
127.0.0.1: no multicast, unicast discovery of the peers on 127.0.0.1 (participant indexes
allocated automatically, up to 20 participants on the machine per domain).
"""

#: Cyclone DDS on loopback only: no multicast, unicast discovery of peers on 127.0.0.1
LOOPBACK_CONFIG = (
    '<CycloneDDS><Domain id="any"><General><Interfaces>'
    '<NetworkInterface address="127.0.0.1" multicast="false"/></Interfaces>'
    '<AllowMulticast>false</AllowMulticast></General><Discovery>'
    '<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>'
    '<Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>')

DOMAIN_IDS = range(0, 233)      # DDS domain ids the RTPS port mapping allows (port base 7400, gain 250)
