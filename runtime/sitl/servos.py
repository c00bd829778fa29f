"""Virtual Dynamixel AX-12A servos on a pseudo-terminal, speaking Protocol 1.0.

``VirtualServoBus`` opens a pty (``os.openpty()``, the slave set raw with termios) and
answers, from a background thread, the instruction packets that the companion's
``ServoBus`` (runtime/flight/servos.py, the unmodified dynamixel-sdk) writes to the slave
path, exactly as four AX-12A on a half-duplex TTL bus would:

    instruction  FF FF ID LEN INST P1..Pn CHK      LEN = n + 2
    status       FF FF ID LEN ERR  P1..Pn CHK      CHK = ~(ID + LEN + ... + Pn) & 0xFF

- PING (1): an empty status packet.
- READ (2) address, length: the bytes of the servo's 50-byte control table.
- WRITE (3) address, data...: written into the table (read-only bytes kept).
- SYNC_WRITE (0x83) to the broadcast id 0xFE: address, length, then (id, data...) per
  servo; no status packet, as for every broadcast instruction.

Errors, as the status packet's error byte (Protocol 1.0 bits, ``runtime.flight.servos``):

- a packet for one of our ids whose checksum is wrong: a status packet with the checksum
  bit (0x10) set, as the e-manual specifies;
- a garbled header (bytes that are not FF FF ...): no reply. Without a header there is no
  id to answer for; the parser drops bytes up to the next FF FF, as the servo firmware
  does, so the bus resynchronises on the next good packet. A partial packet left without
  new bytes for ``PARTIAL_TIMEOUT_S`` is dropped too, so one lost byte cannot swallow the
  packets that follow;
- an unknown instruction or malformed parameters: the instruction bit (0x40);
- an address range outside the table: the range bit (0x08).

Fault injection for the tests and for SITL runs: ``set_error(id, bits)`` (bits OR'ed
into every status packet of that servo, e.g. overload 0x20), ``corrupt_next_reply(n)``
(the next status packet sent has its last n bytes bit-flipped, so the client sees a
checksum mismatch), ``drop_replies(seconds)`` (instructions are executed but no status
packet is sent for that long, as with a loose data wire on the return path).

The SITL vehicle reads ``goal_ticks()`` and feeds the plant's tilts back with
``set_present_ticks``; the present position does not follow the goal by itself (the
plant's servo model does that).

Thread-safe (one lock around the tables and the fault settings), and bounded in time:
the thread sleeps in ``select`` with a timeout and wakes on a pipe for ``stop()``.

Real servos answer in hardware whatever the computer is doing, so the answering thread asks
for real-time priority above the plant's and the companion's loop (``priority`` records
what it got) and the interpreter's switch interval is shortened while a bus runs: a busy
machine must not turn into lost servo replies that the real bus would not have.
"""
from __future__ import annotations

import errno
import os
import select
import sys
import termios
import threading
import time
import tty

import numpy as np

from ..core.realtime import RT_PRIORITY, raise_priority
from ..link.ax12 import ADDR_GOAL_POSITION, ADDR_ID, ADDR_PRESENT_POSITION, ERROR_FLAG, MODEL_AX12A

HEADER = b"\xff\xff"
BROADCAST_ID = 0xFE
INST_PING, INST_READ, INST_WRITE, INST_SYNC_WRITE = 0x01, 0x02, 0x03, 0x83
ERR_RANGE, ERR_CHECKSUM, ERR_INSTRUCTION = (ERROR_FLAG[k] for k in ("range", "checksum", "instruction"))

TABLE_SIZE = 50
ADDR_GOAL, ADDR_PRESENT = ADDR_GOAL_POSITION, ADDR_PRESENT_POSITION
#: Bytes the master cannot change: model, firmware, id, and 36..46 (present values,
#: registered, moving). The id is fixed here: the bus is keyed by the ids it was made with.
READ_ONLY = frozenset([0, 1, 2, ADDR_ID, *range(36, 47)])

#: A partial packet with no new byte for this long is dropped (s).
PARTIAL_TIMEOUT_S = 0.01
#: The thread's select timeout when idle (s); bounds how late it sees ``stop()``.
IDLE_TIMEOUT_S = 0.1
#: The interpreter's thread switch interval while a bus runs (s; Python's default is 5 ms). The
#: bus thread shares the interpreter lock with the plant: a request that arrives while the plant
#: computes waits for the lock up to this long, and the companion's reply timeout is ~8 ms.
SWITCH_INTERVAL_S = 0.0005


def checksum(body: bytes) -> int:
    """Protocol 1.0 checksum of ID..last parameter: ~sum & 0xFF."""
    return ~sum(body) & 0xFF


def make_packet(ident: int, code: int, params: bytes = b"") -> bytes:
    """An instruction (code = instruction) or status (code = error byte) packet."""
    body = bytes([ident, len(params) + 2, code]) + bytes(params)
    return HEADER + body + bytes([checksum(body)])


def default_table(ident: int) -> bytearray:
    """The AX-12A control table after power-on (ROBOTIS e-manual defaults), 50 bytes."""
    t = bytearray(TABLE_SIZE)
    word = {0: MODEL_AX12A, 6: 0, 8: 1023, 14: 1023, 30: 512, 34: 1023, 36: 512, 48: 32}
    byte = {2: 24, 3: ident, 4: 1, 5: 250, 11: 70, 12: 60, 13: 140, 16: 2, 17: 36, 18: 36,
            26: 1, 27: 1, 28: 32, 29: 32, 42: 120, 43: 30}
    for addr, value in word.items():
        t[addr:addr + 2] = int(value).to_bytes(2, "little")
    for addr, value in byte.items():
        t[addr] = value
    return t


def split_packets(buf: bytearray) -> list[tuple[int, int, bytes, bool]]:
    """Take the complete packets out of ``buf`` (consumed in place).

    Returns (id, instruction, parameters, checksum_ok) per packet. Bytes before a header
    are dropped; an incomplete packet stays in ``buf``.
    """
    out: list[tuple[int, int, bytes, bool]] = []
    while True:
        start = buf.find(HEADER)
        if start < 0:
            del buf[:max(len(buf) - 1, 0)]  # keep a trailing FF: it may start a header
            return out
        del buf[:start]
        if len(buf) >= 3 and buf[2] == 0xFF:  # FF FF FF: the first FF was noise
            del buf[0]
            continue
        if len(buf) < 4:
            return out
        length = buf[3]
        if length < 2:
            del buf[:2]
            continue
        if len(buf) < length + 4:
            return out
        body, chk = bytes(buf[2:length + 3]), buf[length + 3]
        del buf[:length + 4]
        out.append((body[0], body[2], body[3:], chk == checksum(body)))


class VirtualServoBus:
    """AX-12A servos (default ids 1..4) answering Protocol 1.0 on a pseudo-terminal."""

    def __init__(self, ids=(1, 2, 3, 4)):
        self.ids = tuple(int(i) for i in ids)
        self._tables = {i: default_table(i) for i in self.ids}
        self._error_bits = {i: 0 for i in self.ids}
        self._corrupt_bytes = 0
        self._drop_until = 0.0
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._master = self._slave = -1     # the pty's and the wake pipe's fds, open from start() to stop()
        self._wake_r = self._wake_w = -1
        self._slave_path: str | None = None
        self._link: str | None = None
        self.priority = None       # the answering thread's scheduling (runtime.core.realtime.raise_priority)
        self.packets_received = 0  # instruction packets parsed (any id, good or bad checksum)
        self.replies_sent = 0
        self.replies_dropped = 0

    # -- life cycle --------------------------------------------------------------------
    def start(self, link: str | None = None) -> "VirtualServoBus":
        """Open the pty, start answering; ``link``: also make a symlink at that path."""
        if self._thread is not None:
            raise RuntimeError("VirtualServoBus already started")
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave, termios.TCSANOW)  # no echo, no line discipline
        os.set_blocking(self._master, False)
        self._slave_path = os.ttyname(self._slave)
        self._wake_r, self._wake_w = os.pipe()
        self._stop.clear()
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        self._thread = threading.Thread(target=self._serve, name="virtual-ax12a", daemon=True)
        self._thread.start()
        if link is not None:              # the path appears once something answers on it
            self._make_link(link)
        return self

    def _make_link(self, link: str) -> None:
        if os.path.islink(link):
            os.unlink(link)
        elif os.path.exists(link):
            raise FileExistsError(f"{link} exists and is not a symlink; not replacing it")
        assert self._slave_path is not None      # start() opened the pty first
        os.symlink(self._slave_path, link)
        self._link = link

    def stop(self) -> None:
        """Stop the thread (within ~IDLE_TIMEOUT_S), close the pty, remove the link."""
        if self._thread is None:
            return
        self._stop.set()
        os.write(self._wake_w, b"x")
        self._thread.join(timeout=2.0)
        self._thread = None
        for fd in (self._master, self._slave, self._wake_r, self._wake_w):
            os.close(fd)
        if self._link is not None and os.path.islink(self._link) \
                and os.readlink(self._link) == self._slave_path:
            os.unlink(self._link)
        self._link = None

    def __enter__(self):
        return self if self._thread is not None else self.start()

    def __exit__(self, *exc):
        self.stop()

    @property
    def port(self) -> str:
        """The path the client opens: the symlink if one was made, else the pty slave."""
        if self._slave_path is None:
            raise RuntimeError("VirtualServoBus not started")
        return self._link or self._slave_path

    # -- the vehicle's side ------------------------------------------------------------
    def goal_ticks(self) -> np.ndarray:
        """Goal position (address 30) of each servo, in ``ids`` order, (n,) int ticks."""
        with self._lock:
            return np.array([self._word(i, ADDR_GOAL) for i in self.ids], dtype=int)

    def set_present_ticks(self, ticks: np.ndarray) -> None:
        """Set present position (address 36) of each servo, (n,) ticks clipped to 0..1023."""
        ticks = np.clip(np.rint(np.asarray(ticks, float)), 0, 1023).astype(int)
        if ticks.shape != (len(self.ids),):
            raise ValueError(f"need {len(self.ids)} ticks, got shape {ticks.shape}")
        with self._lock:
            for ident, t in zip(self.ids, ticks):
                self._tables[ident][ADDR_PRESENT:ADDR_PRESENT + 2] = int(t).to_bytes(2, "little")

    def read_table(self, ident: int, address: int, length: int = 1) -> bytes:
        """Raw bytes of one servo's control table (for tests and diagnostics)."""
        with self._lock:
            return bytes(self._tables[ident][address:address + length])

    # -- fault injection ---------------------------------------------------------------
    def set_error(self, ident: int, bits: int) -> None:
        """Report error ``bits`` (Protocol 1.0 error byte) in every status packet of ``ident``."""
        with self._lock:
            self._error_bits[ident] = int(bits) & 0x7F

    def corrupt_next_reply(self, n_bytes: int = 1) -> None:
        """Flip the bits of the last ``n_bytes`` (checksum first) of the next status packet."""
        with self._lock:
            self._corrupt_bytes = max(int(n_bytes), 0)

    def drop_replies(self, seconds: float) -> None:
        """Execute instructions but send no status packet for the next ``seconds`` (s)."""
        with self._lock:
            self._drop_until = time.monotonic() + float(seconds)

    # -- the thread --------------------------------------------------------------------
    def _serve(self) -> None:
        self.priority = raise_priority(RT_PRIORITY + 1)
        buf = bytearray()
        while not self._stop.is_set():
            timeout = PARTIAL_TIMEOUT_S if buf else IDLE_TIMEOUT_S
            ready, _, _ = select.select([self._master, self._wake_r], [], [], timeout)
            if self._wake_r in ready:
                return
            if not ready:
                buf.clear()  # a partial packet that stopped arriving
                continue
            data = self._read_master()
            if data:
                buf += data
                for packet in split_packets(buf):
                    self.packets_received += 1
                    self._send(self._handle(*packet))

    def _read_master(self) -> bytes:
        try:
            return os.read(self._master, 4096)
        except BlockingIOError:
            return b""
        except OSError as exc:  # EIO: no process has the slave open (we hold it, but be safe)
            if exc.errno != errno.EIO:
                raise
            time.sleep(PARTIAL_TIMEOUT_S)
            return b""

    def _send(self, reply: bytes | None) -> None:
        if reply is None:
            return
        with self._lock:
            if time.monotonic() < self._drop_until:
                self.replies_dropped += 1
                return
            reply = self._apply_corruption(reply)
        try:
            os.write(self._master, reply)
            self.replies_sent += 1
        except BlockingIOError:  # the client's input queue is full: the reply is lost
            self.replies_dropped += 1

    def _apply_corruption(self, reply: bytes) -> bytes:
        n = min(self._corrupt_bytes, len(reply) - 2)
        if n <= 0:
            return reply
        self._corrupt_bytes = 0
        out = bytearray(reply)
        for k in range(len(out) - n, len(out)):
            out[k] ^= 0xFF
        return bytes(out)

    # -- the servos --------------------------------------------------------------------
    def _handle(self, ident: int, inst: int, params: bytes, ok: bool) -> bytes | None:
        """Execute one instruction packet; the status packet to send, or None."""
        with self._lock:
            if ident == BROADCAST_ID:
                if ok and inst == INST_SYNC_WRITE:
                    self._sync_write(params)
                return None
            if ident not in self._tables:
                return None
            if not ok:
                return self._status(ident, ERR_CHECKSUM)
            return self._execute(ident, inst, params)

    def _execute(self, ident: int, inst: int, params: bytes) -> bytes:
        if inst == INST_PING and not params:
            return self._status(ident)
        if inst == INST_READ and len(params) == 2:
            addr, n = params
            if addr + n > TABLE_SIZE or n == 0:
                return self._status(ident, ERR_RANGE)
            return self._status(ident, 0, bytes(self._tables[ident][addr:addr + n]))
        if inst == INST_WRITE and len(params) >= 2:
            if not self._write(ident, params[0], params[1:]):
                return self._status(ident, ERR_RANGE)
            return self._status(ident)
        return self._status(ident, ERR_INSTRUCTION)

    def _sync_write(self, params: bytes) -> None:
        if len(params) < 2 or params[1] == 0:
            return
        addr, n = params[0], params[1]
        block = params[2:]
        for k in range(0, len(block) - n, n + 1):
            ident = block[k]
            if ident in self._tables:
                self._write(ident, addr, block[k + 1:k + 1 + n])

    def _write(self, ident: int, addr: int, data: bytes) -> bool:
        if addr + len(data) > TABLE_SIZE:
            return False
        table = self._tables[ident]
        for k, value in enumerate(data):
            if addr + k not in READ_ONLY:
                table[addr + k] = value
        return True

    def _status(self, ident: int, error: int = 0, params: bytes = b"") -> bytes:
        return make_packet(ident, error | self._error_bits[ident], params)

    def _word(self, ident: int, addr: int) -> int:
        return int.from_bytes(self._tables[ident][addr:addr + 2], "little")
