"""A kernel socket filter that keeps only datagrams that start with a whole MAVLink packet (Linux).

``attach(sock)`` attaches a classic BPF program (SO_ATTACH_FILTER) to a UDP socket. The
kernel runs it on every datagram before queueing it, and drops the datagram unless

- its first byte is a MAVLink start byte (0xFD, MAVLink 2; 0xFE, MAVLink 1), and
- the datagram is at least as long as that first packet: header + payload length byte +
  checksum (+ the 13 signature bytes when the MAVLink 2 signed flag is set).

So a flood of random bytes (which passes about one time in 300) never reaches the
receive queue: it costs the loop no CPU and cannot push the genuine sender's packets out
of the queue or behind a backlog. Everything else (whole packets, sources, CRC,
signature) is still checked in user space (``mavlink_link.screen`` and the parse).
``dropped(sock)`` reads the socket's drop counter (SO_MEMINFO's drops: datagrams the
filter refused, and datagrams dropped because the receive buffer was full), so nothing
is dropped uncounted. Where the kernel refuses the filter (not Linux), ``attach`` returns
False and user space screens everything.
"""
from __future__ import annotations

import ctypes
import socket
import struct

from pymavlink.dialects.v20 import common as mavlink

__all__ = ["attach", "dropped", "program"]

SO_ATTACH_FILTER = 26                # asm-generic/socket.h
SO_MEMINFO = 55
_SK_MEMINFO_DROPS, _SK_MEMINFO_VARS = 8, 9
_UDP_HEADER = 8                      # a UDP socket filter sees the datagram from its UDP header on
_CRC_BYTES = 2
_ACCEPT = 0xFFFF                     # bytes to keep: all of a MAVLink datagram
# classic BPF instructions (linux/filter.h): code, the jumps' (true, false) offsets, k
_LDB_ABS, _ADD_K, _AND_K, _JEQ_K, _JA, _TAX, _LD_LEN, _JGE_X, _RET_K = (
    0x30, 0x04, 0x54, 0x15, 0x05, 0x07, 0x80, 0x3D, 0x06)


def program() -> list[tuple[int, int, int, int]]:
    """The filter as (code, jt, jf, k) instructions (linux/filter.h ``struct sock_filter``)."""
    u = _UDP_HEADER
    v2 = u + mavlink.HEADER_LEN_V2 + _CRC_BYTES
    lines = [
        (_LDB_ABS, 0, 0, u), (_JEQ_K, "v2", 0, mavlink.PROTOCOL_MARKER_V2),
        (_JEQ_K, "v1", "drop", mavlink.PROTOCOL_MARKER_V1),
        "v2", (_LDB_ABS, 0, 0, u + 2), (_AND_K, 0, 0, mavlink.MAVLINK_IFLAG_SIGNED), (_JEQ_K, "unsigned", "signed", 0),
        "unsigned", (_LDB_ABS, 0, 0, u + 1), (_ADD_K, 0, 0, v2), (_JA, 0, 0, "size"),
        "signed", (_LDB_ABS, 0, 0, u + 1), (_ADD_K, 0, 0, v2 + mavlink.MAVLINK_SIGNATURE_BLOCK_LEN), (_JA, 0, 0, "size"),
        "v1", (_LDB_ABS, 0, 0, u + 1), (_ADD_K, 0, 0, u + mavlink.HEADER_LEN_V1 + _CRC_BYTES),
        "size", (_TAX, 0, 0, 0), (_LD_LEN, 0, 0, 0), (_JGE_X, "accept", "drop", 0),   # length >= first packet
        "accept", (_RET_K, 0, 0, _ACCEPT),
        "drop", (_RET_K, 0, 0, 0),
    ]
    return _resolve(lines)


def _resolve(lines):
    """Labels (strings) to the relative jump offsets BPF wants (a jump goes to pc + 1 + offset)."""
    at, pc = {}, 0
    for line in lines:
        if isinstance(line, str):
            at[line] = pc
        else:
            pc += 1
    out: list[tuple] = []
    for line in lines:
        if isinstance(line, str):
            continue
        code, jt, jf, k = line
        pc = len(out)                                       # this instruction's index: jumps are relative to it
        rel = (lambda target, pc=pc: at[target] - pc - 1 if isinstance(target, str) else target)
        out.append((code, 0, 0, rel(k)) if code == _JA else (code, rel(jt), rel(jf), k))
    return out


def attach(sock: socket.socket) -> bool:
    """Attach the filter to sock; True when the kernel took it."""
    code = b"".join(struct.pack("HBBI", *ins) for ins in program())
    buf = ctypes.create_string_buffer(code, len(code))
    fprog = struct.pack("HL", len(code) // 8, ctypes.addressof(buf))      # struct sock_fprog
    try:
        sock.setsockopt(socket.SOL_SOCKET, SO_ATTACH_FILTER, fprog)       # the kernel copies the program
    except OSError:
        return False
    return True


def dropped(sock: socket.socket) -> int | None:
    """The socket's count of datagrams dropped before they were read (None where unknown)."""
    try:
        info = sock.getsockopt(socket.SOL_SOCKET, SO_MEMINFO, 4 * _SK_MEMINFO_VARS)
    except OSError:
        return None
    return struct.unpack(f"{_SK_MEMINFO_VARS}I", info[:4 * _SK_MEMINFO_VARS])[_SK_MEMINFO_DROPS]
