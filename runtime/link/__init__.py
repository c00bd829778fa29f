"""tiltmrac.runtime.link: the wire both ends of a flight speak (docs/flying.md).

- ``mavlink_link``: MAVLink 2 over UDP, with signing and the screening of packets;
- ``socket_filter``: the kernel filter that keeps other traffic off a link's socket;
- ``frames``: conversions between MAVLink's NED/FRD frames and ours;
- ``ax12``: the AX-12A servo's position ticks and status error bits.

The companion (runtime/flight) and the virtual vehicle (runtime/sitl) both use it; it imports
the core only. Nothing in here imports sympy or casadi.
"""
