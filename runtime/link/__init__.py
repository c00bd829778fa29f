"""tiltmrac.runtime.link: the wire both ends of a flight speak (docs/flying.md).

- ``mavlink_link``: MAVLink 2 over UDP, with signing and the screening of packets;
- ``socket_filter``: the kernel filter that keeps other traffic off a link's socket;
- ``frames``: conversions between MAVLink's NED/FRD frames and ours;
- ``ax12``: the AX-12A servo's position ticks and status error bits;
- ``px4_msgs``: the px4_msgs messages of PX4's uXRCE-DDS bridge (1.15 to 1.17) as IDL structs;
- ``dds``: Cyclone DDS for that bridge: loopback configuration, participant, PX4's QoS, topic names.
- ``dds_config``: the loopback configuration and the domain ids, importable without cyclonedds.

The companion (runtime/flight) and the virtual vehicle (runtime/sitl) both use it; it imports
the core only. Nothing in here imports sympy or casadi.
"""
