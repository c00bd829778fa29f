"""One MAVLink 2 connection (dialect common) with the project's security rules.

``open_link(url, source_system=, source_component=, allowed=[(sys, comp)], ...)`` returns a
``MavlinkLink``: ``poll()`` drains the datagrams waiting (non-blocking, within a budget) and
returns the accepted messages; ``send(msg)`` sends one built with ``link.mav.<name>_encode(...)``.

Rules, each drop reported through ``on_reject(reason, msg_type, src)`` (``count`` a 4th
argument when more than one packet is reported at once) and counted in
``link.rejected[reason]``:

- ``bad_crc``: the checksum does not match (pymavlink turns it into a BAD_DATA message);
- ``bad_data``: anything else that does not parse (bad prefix, length, truncated datagram);
- ``unknown_message``: an id outside the common dialect (pymavlink returns those before
  it checks the CRC or the signature, so they are never trusted);
- ``bad_signature``: signed, but not with our key (only with a signing key);
- ``stale_signature``: a correct signature whose timestamp does not advance (a replay);
- ``unsigned``: no signature while ``require_signing``;
- ``foreign_source``: a (system, component) not in ``allowed``;
- ``dropped``: datagrams the kernel dropped before the link read them: refused by the
  socket filter (``socket_filter``: not starting with a whole MAVLink packet) or by a full
  receive buffer; counted per poll and reported once with their number,
  ``on_reject("dropped", "DROPPED", (-1, -1), n)``.

Floods (docs/flying.md, Floods): one ``poll()`` reads at most ``MAX_DATAGRAMS_PER_POLL``
datagrams and stops after ``POLL_BUDGET_S`` of wall time, so a flood cannot stall the
loop; what is left waits in the socket's receive buffer (``RCVBUF_BYTES`` asked for; the
kernel caps it at net.core.rmem_max) for the next poll. On Linux a socket filter
(``socket_filter``) drops, in the kernel, datagrams that do not start with a whole MAVLink
packet, so random bytes never reach the queue. Each datagram that does is screened on its
header bytes before pymavlink parses it (``screen``): it must be a whole number of
MAVLink packets (start byte, length and signature flag adding up to the datagram's size),
at least one of them from an ``allowed`` (system, component); anything else is dropped
for a few microseconds instead of a full parse, which keeps the drain far faster than a
flood of random datagrams and so keeps the genuine sender's packets getting through.
A real sender (pymavlink, mavlink-router) puts whole packets in each datagram.

Transport: ``udpin:HOST:PORT`` binds HOST (a loopback address unless ``allow_remote``)
and replies to the last peer whose packet was accepted; ``udpout:HOST:PORT`` connects a
socket to HOST:PORT, so the kernel drops datagrams from anyone else. PORT 0 binds an
ephemeral port (``link.address`` tells which). IPv4 only.

Serial (a Pixhawk's USB or TELEM port, the link of PX4 <= 1.13 airframes):
``serial:PATH[:BAUD]`` opens the tty PATH (BAUD default ``SERIAL_BAUD``, PX4's companion rate)
raw and exclusive. A serial line is a byte stream, not datagrams: a packet may arrive in
pieces over several polls, so the parser keeps a partial packet for the next read and
nothing is screened on its header (``screen`` is for datagrams); bytes that are not
MAVLink are rejected by the parser (``bad_data``) and it resynchronizes on the next start
byte. ``pty:PATH`` is the other end, for the SITL vehicle: it makes a pseudo-terminal, sets
it raw and links its slave at PATH, where ``serial:PATH`` opens it as it would the
autopilot's port (``tiltmrac sitl --autopilot pty:PATH``).

Where this departs from pymavlink's own ``mavutil`` (and why): it uses the v20 common
dialect module directly (``mavutil`` picks the dialect and MAVLink 1/2 from environment
variables and, on the first MAVLink 2 packet of a link that started as MAVLink 1,
replaces its MAVLink object, losing a signing setup); it never sets SO_REUSEADDR (with
it, a second process may bind the same UDP port and take the packets); a signature is
checked before its timestamp is recorded (pymavlink records the timestamp of a packet
whose signature then fails, so one forged packet with a far-future timestamp makes
every genuine packet of that stream look replayed); and the signing timestamp of
outgoing packets follows the wall clock (pymavlink adds one 10 us tick per packet, so
a peer that restarts after a minute would reject the stream as too old).
"""
from __future__ import annotations

import collections
import errno
import hashlib
import hmac
import ipaddress
import os
import select
import socket
import stat
import struct
import time
import tty
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Protocol

from pymavlink.dialects.v20 import common as mavlink

from ..core.schema import InputError
from . import socket_filter

REASONS = ("bad_crc", "bad_data", "unknown_message", "bad_signature", "stale_signature", "unsigned",
           "foreign_source", "dropped")
KEY_BYTES = 32
MAX_DATAGRAMS_PER_POLL = 512            # bounds one poll() under a flood
#: Wall time one poll() may spend reading (s): the two links take 2 ms of the 6.7 ms period at most,
#: which leaves the control step its time under any flood. At 5-13 us of CPU per screened datagram
#: (idle to loaded machine) a poll drains 75-200 of them: 11,000-30,000 a second per link at 150 Hz.
POLL_BUDGET_S = 1e-3
#: Receive buffer asked for (bytes; Linux doubles it, capped at net.core.rmem_max): ~630 small
#: datagrams, which the polls drain in 20-55 ms, so a genuine packet at the back of a full queue is
#: still well younger than autopilot.attitude_timeout_s (0.1 s). A bigger buffer would lose fewer
#: packets in a flood but hand them over later than that; the kernel's default holds 256.
RCVBUF_BYTES = 256 << 10
UDP_MAX = 65535
#: The companion link's baud rate on PX4's serial ports (SER_TEL2_BAUD / the USB CDC default).
SERIAL_BAUD = 921600
#: Bytes one read of a serial stream takes at most (a poll reads until empty, within its budget).
STREAM_CHUNK = 4096
#: s a send waits for a full tty buffer to drain before it drops the rest of the packet.
STREAM_WRITE_WAIT_S = 2e-3
SCHEMES = ("udpin", "udpout", "serial", "pty")
_CRC_BYTES = 2                          # the checksum after each packet's payload (pymavlink names no constant)
_EPOCH_2015 = 1420070400                # MAVLink signing timestamps count 10 us from 2015-01-01 UTC
_UNKNOWN_SRC = (-1, -1)

class RejectCallback(Protocol):
    """on_reject(reason, msg_type, src[, count]): one rejected packet, or count of them at once."""

    def __call__(self, reason: str, msg_type: str, src: tuple, count: int = 1, /) -> None: ...


class SigningKeyError(InputError):
    """A signing key file that is missing, unreadable, of the wrong size, or readable by others: a
    rejected input like the configuration that names it (source: "signing key PATH")."""


def load_signing_key(path: str | Path, *, check_permissions: bool = True) -> bytes:
    """The 32-byte MAVLink 2 signing key stored in the file at path.

    The file holds the 32 raw bytes, or 64 hexadecimal characters (surrounding whitespace
    ignored). With check_permissions, a file that group or others may read is refused
    (chmod 600). Errors name the file, never its content.
    """
    p = Path(path)
    try:
        mode = p.stat().st_mode
        data = p.read_bytes()
    except OSError as err:
        raise SigningKeyError(None, f"cannot read ({err.strerror or err})", f"signing key {p}") from None
    if not stat.S_ISREG(mode):
        raise SigningKeyError(None, "not a regular file", f"signing key {p}")
    if check_permissions and mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise SigningKeyError(None, f"readable by group or others (mode {stat.S_IMODE(mode):o}); chmod 600 it",
                              f"signing key {p}")
    return _parse_key(data, p)


def _parse_key(data: bytes, p: Path) -> bytes:
    """The key from a file's bytes: 32 raw bytes or 64 hex characters."""
    if len(data) == KEY_BYTES:
        return bytes(data)
    text = data.strip()
    if len(text) == 2 * KEY_BYTES:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            raise SigningKeyError(None, "64 characters but not hexadecimal", f"signing key {p}") from None
    raise SigningKeyError(None, f"{len(data)} bytes; expected {KEY_BYTES} raw bytes or {2 * KEY_BYTES} hexadecimal "
                          "characters", f"signing key {p}")


def signing_timestamp_now() -> int:
    """The current MAVLink 2 signing timestamp: 10 us units since 2015-01-01 UTC."""
    return int(max(time.time() - _EPOCH_2015, 0.0) * 100_000)


class _SecureMAVLink(mavlink.MAVLink):
    """pymavlink's MAVLink with the signature checked before its timestamp is trusted."""

    def __init__(self, file, srcSystem: int, srcComponent: int):
        super().__init__(file, srcSystem=srcSystem, srcComponent=srcComponent)
        self.robust_parsing = True
        self.last_signature_failure: str | None = None

    def check_signature(self, msgbuf, srcSystem: int, srcComponent: int) -> bool:
        """True when msgbuf's 6-byte signature is ours and its timestamp advances its stream."""
        self.last_signature_failure = None
        link_id = msgbuf[-13]
        tlow, thigh = struct.unpack("<IH", bytes(msgbuf[-12:-6]))
        timestamp = tlow + (thigh << 32)
        expected = hashlib.sha256(self.signing.secret_key + bytes(msgbuf[:-6])).digest()[:6]
        if not hmac.compare_digest(expected, bytes(msgbuf[-6:])):
            self.last_signature_failure = "bad_signature"
            return False
        stream = (link_id, srcSystem, srcComponent)
        last = self.signing.stream_timestamps.get(stream)
        too_old = timestamp <= last if last is not None else timestamp + 6_000_000 < self.signing.timestamp
        if too_old:                                 # a replay, or a new stream over a minute behind us
            self.last_signature_failure = "stale_signature"
            return False
        self.signing.stream_timestamps[stream] = timestamp
        self.signing.timestamp = max(self.signing.timestamp, timestamp)
        return True

    def send(self, mavmsg, force_mavlink1: bool = False) -> None:
        """Send one message; its signing timestamp (if signing) is at least the wall clock."""
        if self.signing.sign_outgoing:
            self.signing.timestamp = max(self.signing.timestamp, signing_timestamp_now())
        super().send(mavmsg, force_mavlink1=force_mavlink1)


@dataclass(frozen=True)
class Endpoint:
    """A parsed link url: mode "udpin" (bind) or "udpout" (connect) with an IPv4 host and port, or
    "serial" (open a tty) / "pty" (make one) with a path and a baud rate."""
    mode: str
    host: str = ""
    port: int = 0
    path: str = ""
    baud: int = 0

    @property
    def stream(self) -> bool:
        """True for a byte stream (serial, pty), False for datagrams (udp)."""
        return self.mode in ("serial", "pty")


def parse_url(url: str) -> Endpoint:
    """``udpin:HOST:PORT``, ``udpout:HOST:PORT`` (HOST resolved to IPv4), ``serial:PATH[:BAUD]`` or
    ``pty:PATH`` -> Endpoint; raises ValueError naming the url and what is wrong."""
    scheme, sep, rest = url.partition(":")
    if scheme in ("serial", "pty"):
        return _parse_tty_url(url, scheme, rest)
    host, sep2, port = rest.rpartition(":")
    if scheme not in ("udpin", "udpout") or not sep or not sep2:
        raise ValueError(f"link url {url!r}: expected udpin:HOST:PORT, udpout:HOST:PORT or serial:PATH[:BAUD]")
    if not host:
        raise ValueError(f"link url {url!r}: no host; name the address to bind or reach (127.0.0.1)")
    try:
        port_n = int(port)
    except ValueError:
        raise ValueError(f"link url {url!r}: port {port!r} is not a number") from None
    if not 0 <= port_n <= 65535 or (scheme == "udpout" and port_n == 0):
        raise ValueError(f"link url {url!r}: port out of range")
    try:
        addr = socket.getaddrinfo(host, port_n, socket.AF_INET, socket.SOCK_DGRAM)[0][4][0]
    except socket.gaierror as err:
        raise ValueError(f"link url {url!r}: cannot resolve {host!r} ({err})") from None
    return Endpoint(scheme, str(addr), port_n)


def _parse_tty_url(url: str, scheme: str, rest: str) -> Endpoint:
    """``serial:PATH[:BAUD]`` / ``pty:PATH`` -> Endpoint (a BAUD is digits after the path's last colon)."""
    path, sep, baud = rest.rpartition(":")
    if not sep or not baud.isdigit():
        path, baud = rest, ""
    if not path:
        example = f"serial:/dev/ttyACM0:{SERIAL_BAUD}" if scheme == "serial" else "pty:/tmp/tiltmrac-autopilot"
        raise ValueError(f"link url {url!r}: no path; name the tty ({example})")
    if scheme == "pty" and baud:
        raise ValueError(f"link url {url!r}: a pty has no baud rate; use pty:PATH")
    rate = int(baud) if baud else SERIAL_BAUD
    if not 1 <= rate <= 10_000_000:
        raise ValueError(f"link url {url!r}: baud {rate} out of range")
    return Endpoint(scheme, path=path, baud=rate)


class _UdpTransport:
    """A non-blocking UDP socket: bound (udpin, replies to the last accepted peer) or connected (udpout)."""

    def __init__(self, ep: Endpoint, allow_remote: bool):
        if not ipaddress.ip_address(ep.host).is_loopback and not allow_remote:
            raise PermissionError(f"{ep.mode}:{ep.host}:{ep.port} is not a loopback address; "
                                  "pass allow_remote=True to use a network interface")
        self.mode = ep.mode
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
            self.rcvbuf = self.sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)   # what the kernel gave
            self.filtered = socket_filter.attach(self.sock)  # before bind: no datagram skips the filter
            if ep.mode == "udpin":
                self.sock.bind((ep.host, ep.port))
            else:
                self.sock.connect((ep.host, ep.port))
            self.sock.setblocking(False)
        except OSError:
            self.sock.close()
            raise
        os.set_inheritable(self.sock.fileno(), False)
        self.peer: tuple | None = None if ep.mode == "udpin" else (ep.host, ep.port)
        self.unsent = 0                              # packets dropped: no peer yet, or refused
        self._drops_seen = 0

    def new_drops(self) -> int:
        """Datagrams the kernel dropped since the last call (its socket filter, or a full buffer)."""
        total = socket_filter.dropped(self.sock)
        if total is None:
            return 0
        n, self._drops_seen = total - self._drops_seen, total
        return n

    @property
    def address(self) -> tuple:
        """The local (host, port) of the socket."""
        return self.sock.getsockname()

    def recv(self) -> tuple[bytes, tuple] | None:
        """One waiting datagram and its sender, or None when nothing waits."""
        try:
            return self.sock.recvfrom(UDP_MAX)
        except (BlockingIOError, InterruptedError):
            return None
        except ConnectionRefusedError:               # ICMP port unreachable from an earlier send
            return None

    def note_peer(self, addr: tuple | None) -> None:
        """Remember addr as the peer to reply to (udpin; called for accepted packets only)."""
        if self.mode == "udpin":
            self.peer = addr

    def write(self, buf: bytes) -> None:
        """Send one packet to the peer; dropped (and counted in unsent) when there is none or it refuses."""
        try:
            if self.mode == "udpout":
                self.sock.send(buf)
            elif self.peer is not None:
                self.sock.sendto(buf, self.peer)
            else:
                self.unsent += 1
        except OSError as err:
            if err.errno not in (errno.ECONNREFUSED, errno.EAGAIN, errno.EWOULDBLOCK, errno.ENOBUFS):
                raise
            self.unsent += 1

    def fileno(self) -> int:
        return self.sock.fileno()

    def close(self) -> None:
        self.sock.close()


class _StreamTransport:
    """A raw, non-blocking tty: the companion's serial port (serial:) or a pty this end makes (pty:).

    serial: opened with pyserial (baud, 8N1, raw, exclusive). pty: ``os.openpty()``, the slave set raw
    and held open (so reads of the master never fail while no client has it open) and linked at the
    path; the link is removed on close. Reads and writes go to the file descriptor directly.
    """

    def __init__(self, ep: Endpoint):
        self.mode, self.path = ep.mode, ep.path
        self._serial: Any = None                     # a pyserial Serial (untyped), or None
        self._slave: int | None = None
        self._link: str | None = None
        self.unsent = 0                              # packets dropped (or cut) at a full tty buffer
        self.read_errors = 0                         # reads that failed (a device that went away)
        if ep.mode == "serial":
            self.fd = self._open_serial(ep)
        else:
            self.fd = self._open_pty(ep.path)
        os.set_blocking(self.fd, False)
        os.set_inheritable(self.fd, False)

    def _open_serial(self, ep: Endpoint) -> int:
        import serial  # pyserial; only a serial link needs it

        try:
            self._serial = serial.Serial(ep.path, ep.baud, timeout=0, write_timeout=0, exclusive=True)
        except (serial.SerialException, ValueError) as err:
            raise OSError(f"serial:{ep.path}: cannot open ({err})") from None
        return self._serial.fileno()                 # pyserial owns the fd: closed with its object

    def _open_pty(self, path: str) -> int:
        if os.path.lexists(path) and not os.path.islink(path):
            raise FileExistsError(f"pty:{path}: exists and is not a symlink; not replacing it")
        master, slave = os.openpty()
        tty.setraw(slave)
        self._slave = slave
        if os.path.islink(path):
            os.unlink(path)                          # a stale link of an earlier run
        os.symlink(os.ttyname(slave), path)
        self._link = path
        return master

    def new_drops(self) -> int:
        """0: a tty has no kernel-side filter or datagram queue to drop from."""
        return 0

    @property
    def address(self) -> tuple:
        """(path, 0): the tty's path (a pty's link)."""
        return (self.path, 0)

    def fileno(self) -> int:
        return self.fd

    def recv(self) -> tuple[bytes, None] | None:
        """The bytes waiting (up to STREAM_CHUNK), or None when nothing waits."""
        try:
            data = os.read(self.fd, STREAM_CHUNK)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError:                              # EIO: the device went away; liveness tells the loop
            self.read_errors += 1
            return None
        return (data, None) if data else None

    def note_peer(self, addr) -> None:
        """Nothing to remember: a tty has one peer."""

    def write(self, buf: bytes) -> None:
        """Write one packet; a tty buffer that stays full for STREAM_WRITE_WAIT_S drops the rest (unsent)."""
        view, t_end = memoryview(buf), time.monotonic() + STREAM_WRITE_WAIT_S
        while view:
            try:
                view = view[os.write(self.fd, view):]
            except (BlockingIOError, InterruptedError):
                left = t_end - time.monotonic()
                if left <= 0 or not select.select([], [self.fd], [], left)[1]:
                    self.unsent += 1
                    return
            except OSError:
                self.unsent += 1
                return

    def close(self) -> None:
        if self._serial is not None:
            self._serial.close()
        else:
            os.close(self.fd)
        if self._slave is not None:
            os.close(self._slave)
        if self._link is not None and os.path.islink(self._link):
            os.unlink(self._link)


class MavlinkLink:
    """One MAVLink 2 link (see the module docstring); build it with open_link()."""

    def __init__(self, transport: _UdpTransport | _StreamTransport, mav: _SecureMAVLink, allowed: Iterable[tuple],
                 require_signing: bool, on_reject: RejectCallback | None):
        self.transport = transport
        self.mav = mav
        self.allowed = frozenset((int(s), int(c)) for s, c in allowed)
        self.require_signing = require_signing
        self.on_reject = on_reject
        self.rejected: collections.Counter = collections.Counter({r: 0 for r in REASONS})
        self.received = 0                            # accepted messages
        self.datagrams = 0                           # datagrams read
        self.budget_hits = 0                         # polls that stopped at the budget with data left

    @property
    def address(self) -> tuple:
        """The local (host, port) of the socket (the bound port of udpin:HOST:0)."""
        return self.transport.address

    @property
    def signing(self) -> bool:
        """True when this link signs what it sends and checks what it receives."""
        return self.mav.signing.secret_key is not None

    def poll(self, budget_s: float = POLL_BUDGET_S, max_datagrams: int = MAX_DATAGRAMS_PER_POLL) -> list:
        """The accepted messages of the datagrams waiting, in arrival order; never blocks.

        Reads until the socket is empty, max_datagrams were read, or budget_s (s, wall
        time) has passed; datagrams left wait for the next poll (``budget_hits`` counts
        polls that stopped early).
        """
        out = []
        t_end = time.monotonic() + budget_s
        for k in range(max_datagrams):
            if k and time.monotonic() > t_end:
                self.budget_hits += 1
                break
            got = self.transport.recv()
            if got is None:
                break
            data, addr = got
            self.datagrams += 1
            accepted = self._take_datagram(data)
            if accepted:
                self.transport.note_peer(addr)
                out.extend(accepted)
        else:
            self.budget_hits += 1
        drops = self.transport.new_drops()
        if drops:
            self._count("dropped", "DROPPED", _UNKNOWN_SRC, drops)
        self.received += len(out)
        return out

    def wait_readable(self, timeout_s: float) -> bool:
        """Wait up to timeout_s (s) for a datagram on the socket; whether one is waiting."""
        readable, _, _ = select.select([self.transport.fileno()], [], [], max(timeout_s, 0.0))
        return bool(readable)

    def send(self, msg: Any) -> None:
        """Send one message (built with self.mav.<name>_encode), signed when the link signs."""
        self.mav.send(msg)

    def close(self) -> None:
        """Close the socket."""
        self.transport.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------------ parsing
    def _take_datagram(self, data: bytes) -> list:
        """The accepted messages of one datagram (screened on its header bytes, then parsed), or of
        the bytes a stream gave (parsed; a partial packet waits for the next read)."""
        if isinstance(self.transport, _StreamTransport):
            return self._parse_bytes(data)
        verdict = screen(data, self.allowed)
        if verdict is None:
            return self._parse_datagram(data)
        reason, packets = verdict
        msg_type, src = _describe_raw(data)
        for _ in range(packets):
            self._count(reason, msg_type, src)
        return []

    def _parse_datagram(self, data: bytes) -> list:
        """The accepted messages of one datagram (a datagram never continues into the next)."""
        accepted = self._parse_bytes(data)
        if self.mav.buf_len() > 0:                    # a packet cut short by the datagram's end
            self._reject_raw("bad_data", bytes(self.mav.buf[self.mav.buf_index:]))
            self._reset_parser()
        return accepted

    def _parse_bytes(self, data: bytes) -> list:
        """The accepted messages that data completes (what is left of a packet stays in the parser)."""
        accepted = []
        m = self.mav.parse_char(data)
        while m is not None:
            reason = self._verdict(m)
            if reason is None:
                accepted.append(m)
            else:
                self._reject(reason, m)
            m = self.mav.parse_char(b"")
        return accepted

    def _verdict(self, m) -> str | None:
        """None to accept m, else the reason to drop it."""
        if m.get_type() == "BAD_DATA":
            return "bad_crc" if "CRC" in str(getattr(m, "reason", "")) else "bad_data"
        if isinstance(m, mavlink.MAVLink_unknown):
            return "unknown_message"
        signed_flag = bool(m.get_header().incompat_flags & mavlink.MAVLINK_IFLAG_SIGNED)
        if self.signing and signed_flag and not m.get_signed():
            return self.mav.last_signature_failure or "bad_signature"
        if self.require_signing and not m.get_signed():
            return "unsigned"
        if (m.get_srcSystem(), m.get_srcComponent()) not in self.allowed:
            return "foreign_source"
        return None

    def _reject(self, reason: str, m) -> None:
        if m.get_type() == "BAD_DATA" or isinstance(m, mavlink.MAVLink_unknown):
            self._reject_raw(reason, bytes(m.get_msgbuf()))
            return
        self._count(reason, m.get_type(), (m.get_srcSystem(), m.get_srcComponent()))

    def _reject_raw(self, reason: str, buf: bytes) -> None:
        msg_type, src = _describe_raw(buf)
        self._count(reason, msg_type, src)

    def _count(self, reason: str, msg_type: str, src: tuple, n: int = 1) -> None:
        self.rejected[reason] += n
        if self.on_reject is not None:
            self.on_reject(reason, msg_type, src) if n == 1 else self.on_reject(reason, msg_type, src, n)

    def _reset_parser(self) -> None:
        self.mav.buf = bytearray()
        self.mav.buf_index = 0
        self.mav.expected_length = mavlink.HEADER_LEN_V1 + 2


def screen(data: bytes, allowed: frozenset) -> tuple[str, int] | None:
    """None when datagram data may hold an accepted packet, else (reason, packets it counts as).

    Looks only at header bytes (no CRC, no signature: the full parse checks those):
    data must be a whole number of MAVLink 2 or 1 packets, each of the size its length
    byte and (MAVLink 2) signature flag give, and at least one must come from an
    ``allowed`` (system, component). ("bad_data", 1) for a datagram that is not whole
    packets; ("foreign_source", n) for n whole packets none of which is from an allowed
    source.
    """
    off, n, packets, ours = 0, len(data), 0, False
    while off < n:
        magic = data[off]
        if magic == mavlink.PROTOCOL_MARKER_V2 and off + mavlink.HEADER_LEN_V2 <= n:
            signed = data[off + 2] & mavlink.MAVLINK_IFLAG_SIGNED
            size = mavlink.HEADER_LEN_V2 + data[off + 1] + _CRC_BYTES + (
                mavlink.MAVLINK_SIGNATURE_BLOCK_LEN if signed else 0)
            src = (data[off + 5], data[off + 6])
        elif magic == mavlink.PROTOCOL_MARKER_V1 and off + mavlink.HEADER_LEN_V1 <= n:
            size = mavlink.HEADER_LEN_V1 + data[off + 1] + _CRC_BYTES
            src = (data[off + 3], data[off + 4])
        else:
            return "bad_data", 1
        if off + size > n:
            return "bad_data", 1
        ours = ours or src in allowed
        off += size
        packets += 1
    if packets == 0:
        return "bad_data", 1
    return None if ours else ("foreign_source", packets)


def _describe_raw(buf: bytes) -> tuple[str, tuple]:
    """(claimed message type, claimed (system, component)) of a raw packet; unknown parts as BAD_DATA, (-1, -1)."""
    if len(buf) >= 10 and buf[0] == mavlink.PROTOCOL_MARKER_V2:
        msg_id, src = buf[7] | (buf[8] << 8) | (buf[9] << 16), (buf[5], buf[6])
    elif len(buf) >= 6 and buf[0] == mavlink.PROTOCOL_MARKER_V1:
        msg_id, src = buf[5], (buf[3], buf[4])
    else:
        return "BAD_DATA", _UNKNOWN_SRC
    known = mavlink.mavlink_map.get(msg_id)
    return (known.msgname if known is not None else f"UNKNOWN_{msg_id}"), src


def open_link(url: str, *, source_system: int, source_component: int, allowed: Iterable[tuple],
              signing_key: bytes | None = None, require_signing: bool = False, on_reject: RejectCallback | None = None,
              allow_remote: bool = False, link_id: int = 0) -> MavlinkLink:
    """Open a MAVLink 2 link (see the module docstring).

    url: ``udpin:HOST:PORT``, ``udpout:HOST:PORT``, ``serial:PATH[:BAUD]`` or ``pty:PATH``
    (the module docstring's Transport). source_system / source_component:
    this end's ids (1..255 / 0..255). allowed: the (system, component) pairs whose packets
    are accepted. signing_key: None, 32 bytes, or the path of a key file
    (load_signing_key); with a key every packet sent is signed and every signed packet
    received is checked. require_signing: drop unsigned packets (needs a key).
    on_reject(reason, msg_type, src): called for each dropped packet. allow_remote:
    permit a non-loopback address. link_id: the signing link id (0..255).
    """
    _check_ids(source_system, source_component, link_id)
    allowed = list(allowed)
    if not allowed:
        raise ValueError("allowed is empty: name the (system, component) pairs to accept")
    key = _resolve_key(signing_key)
    if require_signing and key is None:
        raise ValueError("require_signing needs a signing_key")
    ep = parse_url(url)
    transport = _StreamTransport(ep) if ep.stream else _UdpTransport(ep, allow_remote)
    mav = _SecureMAVLink(transport, int(source_system), int(source_component))
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = int(link_id)
        mav.signing.timestamp = signing_timestamp_now()
        mav.signing.allow_unsigned_callback = lambda _mav, _msg_id: True   # classified in _verdict
    return MavlinkLink(transport, mav, allowed, require_signing, on_reject)


def _check_ids(source_system: int, source_component: int, link_id: int) -> None:
    if not 1 <= int(source_system) <= 255:
        raise ValueError(f"source_system must be in 1..255, got {source_system}")
    if not 0 <= int(source_component) <= 255:
        raise ValueError(f"source_component must be in 0..255, got {source_component}")
    if not 0 <= int(link_id) <= 255:
        raise ValueError(f"link_id must be in 0..255, got {link_id}")


def _resolve_key(signing_key) -> bytes | None:
    """None, 32 bytes, or a key file's path -> the key bytes (or None)."""
    if signing_key is None:
        return None
    if isinstance(signing_key, (bytes, bytearray)):
        if len(signing_key) != KEY_BYTES:
            raise SigningKeyError(None, f"{len(signing_key)} bytes, expected {KEY_BYTES}", "signing key")
        return bytes(signing_key)
    return load_signing_key(signing_key)
