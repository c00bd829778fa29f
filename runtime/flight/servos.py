"""The four tilt servos: Dynamixel AX-12A on one TTL bus, Protocol 1.0, via dynamixel-sdk.

``ServoBus`` drives the tilts alpha_i (rad, docs/conventions.md: rotation about body y)
through Robotis' dynamixel-sdk (``PortHandler``, ``PacketHandler(1.0)``,
``GroupSyncWrite``). AX-12A control table (ROBOTIS e-manual), the only addresses used:

    24  torque enable   1 byte   0 off, 1 on
    30  goal position   2 bytes  0..1023 ticks over 0..300 deg, 512 = centre
    32  moving speed    2 bytes  0 = the maximum speed (no speed control)
    36  present position 2 bytes

(The SDK's own Protocol 1.0 sync-write example uses MX-series addresses; these are the
AX-12A ones.) One tick is 300/1024 deg = 0.29 deg (``RAD_PER_TICK``); servo i's tick is

    ticks_i = zero_ticks_i + direction_i * alpha_i / RAD_PER_TICK,

with alpha clipped to +-limit_rad and the ticks to 0..1023.

Timing at 150 Hz (6.7 ms a cycle):

- ``write_goals`` sends ONE SYNC_WRITE packet (4 goals, 20 bytes, 0.2 ms at 1 Mbaud).
  A broadcast instruction has no status packet, so it never waits for a reply.
- ``poll_positions`` reads ONE servo per call, round robin (Protocol 1.0 has no sync
  read), so each tilt is refreshed at 150/4 = 37.5 Hz (or 150/(4 read_every) Hz). A read
  waits for its status packet at most ``tx_time * bytes + 2 latency_ms + 2`` ms: the
  SDK's formula (``PortHandler.setPacketTimeout``), with its fixed ``LATENCY_TIMER``
  (16 ms) replaced by ``latency_ms``. The SDK waits for a reply in a busy loop (the
  serial port is read with timeout 0), so a lost reply costs a full CPU for that long.
- The USB adapter's latency: an FTDI (U2D2, USB2AX, USB2Dynamixel) holds received bytes
  up to its ``latency_timer``, 16 ms by default, before sending them to the host; a read
  then takes ~16 ms and a 150 Hz loop cannot poll. Set it to 1 ms before flying::

      echo 1 | sudo tee /sys/bus/usb-serial/devices/ttyUSB0/latency_timer

  (a udev rule makes it permanent), and pass ``latency_ms=1`` so the reply timeout is
  2 * 1 + 2 = 4 ms instead of the SDK's 2 * 16 + 2 = 34 ms. On a pseudo-terminal (SITL)
  there is no such timer.
- On the wire a read is 8 + 8 bytes (0.16 ms at 1 Mbaud) plus the servo's return delay
  time (EEPROM address 5, 2 us per unit, 250 = 0.5 ms by default); ``open()`` leaves the
  EEPROM alone, so lower it once with the servo tools if the 0.5 ms matters.

Failures never raise out of the loop's calls once ``open()`` succeeded: a timeout or a
corrupt status packet in ``poll_positions`` is counted in ``comm_failures[id]`` (the last
good angles are returned), a port error in ``write_goals`` in ``write_failures``; the
text of the newest is in ``last_error``. Each failure is also reported to the optional
``on_fault(servo_id, what, text)`` callback (``what``: ``FAULTS``; servo_id 0 for the
broadcast write), which ``tiltmrac fly`` turns into rate-limited ``servo_fault`` events
with counts (corrupt bytes on the line show as ``corrupt`` or ``timeout`` reads).
``errors[id]`` is the error byte of the newest status packet from each servo
(``error_names`` decodes it). ``open()`` raises ``ServoBusError`` naming the servo that
does not answer.
"""
from __future__ import annotations

import math
import select
import time
from typing import Any

import numpy as np
from dynamixel_sdk import COMM_RX_CORRUPT, COMM_RX_TIMEOUT, COMM_SUCCESS, GroupSyncWrite, PacketHandler, PortHandler
from numpy.typing import ArrayLike

from ..link.ax12 import (
    ADDR_GOAL_POSITION,
    ADDR_MOVING_SPEED,
    ADDR_PRESENT_POSITION,
    ADDR_TORQUE_ENABLE,
    ERROR_BITS,
    MODEL_AX12A,
    RAD_PER_TICK,
    TICKS_MAX,
)

#: Model numbers (address 0) with the AX-12A's control table: AX-12/12A, AX-18A, AX-12W.
AX_MODELS = {MODEL_AX12A: "AX-12A", 18: "AX-18A", 300: "AX-12W"}
#: The default tilt limit (rad): configs/paper.toml's alpha_max, 60 deg.
DEFAULT_LIMIT_RAD = math.pi / 3
#: Pings per servo in ``open()`` before it is declared missing.
PING_TRIES = 3
#: The latency term of the reply timeout while ``open()`` pings and configures the servos
#: (ms; each try then waits about 2 * 50 + 2 ms). Nothing is in flight yet, so a busy
#: companion computer's slow first replies are waited for rather than taken for a missing
#: servo; the loop's reads use the bus's own ``latency_ms``.
OPEN_LATENCY_MS = 50.0



#: What a failed loop call reports to ``on_fault``: a status packet that fails its checks
#: (corrupt bytes), no (complete) status packet in time, another read failure, the port
#: raising, a failed sync write.
FAULTS = ("corrupt", "timeout", "read", "port", "write")
_READ_FAULTS = {COMM_RX_CORRUPT: "corrupt", COMM_RX_TIMEOUT: "timeout"}


def error_names(bits: int) -> list[str]:
    """Names of the Protocol 1.0 error bits set in ``bits`` (the status packet's error byte)."""
    return [name for bit, name in ERROR_BITS.items() if bits >> bit & 1]


#: Longest wait for a reply byte per SDK poll (s); a byte ends it at once.
READ_WAIT_S = 0.0005


class ServoBusError(RuntimeError):
    """The bus cannot be opened or a servo does not answer during ``open()``; ``silent``: the port
    opened but a servo did not answer (a bus still powering up may answer a moment later)."""

    def __init__(self, text: str, silent: bool = False):
        super().__init__(text)
        self.silent = silent


class _PortHandler(PortHandler):
    """The SDK's PortHandler with the reply timeout's latency term set per bus (ms)."""

    def __init__(self, port_name: str, latency_ms: float):
        super().__init__(port_name)
        self.latency_ms = float(latency_ms)

    def setPacketTimeout(self, packet_length):  # noqa: N802 (the SDK's name)
        """Same formula as the SDK: bytes * ms/byte + 2 * latency + 2 (ms)."""
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = self.tx_time_per_byte * packet_length + 2.0 * self.latency_ms + 2.0

    def readPort(self, length):  # noqa: N802 (the SDK's name)
        """The SDK's read, but with nothing to read it waits up to READ_WAIT_S for a byte instead
        of returning at once: the SDK polls in a busy loop, and a real-time loop spinning there
        would keep the CPU from the kernel's tty worker that delivers the reply."""
        data = super().readPort(length)
        if not data:
            select.select([self.ser], [], [], READ_WAIT_S)
        return data


def _per_servo(value, n: int, name: str) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return arr


class ServoBus:
    """AX-12A tilt servos on one serial port (Protocol 1.0); angles in rad, ticks 0..1023.

    ``zero_ticks``: tick at alpha = 0 per servo (scalar or (n,)); ``direction``: +1 or -1
    per servo (a servo mounted mirrored); ``limit_rad``: |alpha| clip (rad);
    ``read_every``: ``poll_positions`` reads on every read_every-th call;
    ``latency_ms``: the adapter's latency timer, in the reply timeout (ms);
    ``on_fault(servo_id, what, text)``: called for each failed read or write (``FAULTS``).
    """

    def __init__(self, port: str, baud: int, ids=(1, 2, 3, 4), zero_ticks=512, direction=1,
                 limit_rad: float = DEFAULT_LIMIT_RAD, read_every: int = 1,
                 latency_ms: float = 16.0, on_fault=None):
        self.port_name, self.baud = str(port), int(baud)
        self.ids = tuple(int(i) for i in ids)
        n = len(self.ids)
        self.zero_ticks = _per_servo(zero_ticks, n, "zero_ticks")
        self.direction = _per_servo(direction, n, "direction")
        if not np.all(np.abs(self.direction) == 1.0):
            raise ValueError(f"direction must be +1 or -1 per servo, got {direction!r}")
        self.limit_rad = float(limit_rad)
        self.read_every = max(int(read_every), 1)
        self.latency_ms = float(latency_ms)
        self.on_fault = on_fault
        self.errors: dict[int, int] = {i: 0 for i in self.ids}
        self.comm_failures: dict[int, int] = {i: 0 for i in self.ids}
        self.write_failures = 0
        self.last_error: str | None = None
        self.models: dict[int, int] = {}
        self._alpha = np.full(n, np.nan)
        self.read_times = np.full(n, np.nan)  # time.monotonic() of each servo's newest read (s)
        self._goal = np.rint(self.zero_ticks).astype(int)
        self._next, self._calls = 0, 0
        # dynamixel_sdk's port, packet handler and sync writer (the SDK has no types); set by open()
        self._port: Any = None
        self._ph: Any = None
        self._sync: Any = None

    # -- open / close ------------------------------------------------------------------
    def open(self) -> "ServoBus":
        """Open the port at ``baud``, ping each servo, enable torque, moving speed 0 (max);
        replies waited for with OPEN_LATENCY_MS, the loop's with ``latency_ms``."""
        self._port = _PortHandler(self.port_name, max(self.latency_ms, OPEN_LATENCY_MS))
        self._ph = PacketHandler(1.0)
        try:
            self._open_port()
            for ident in self.ids:
                self._init_servo(ident)
        except BaseException:
            self._close_port()
            raise
        self._port.latency_ms = self.latency_ms
        self._sync = GroupSyncWrite(self._port, self._ph, ADDR_GOAL_POSITION, 2)
        return self

    def _open_port(self) -> None:
        try:
            opened = self._port.openPort() and self._port.setBaudRate(self.baud)
        except Exception as exc:  # serial.SerialException, OSError
            raise ServoBusError(f"cannot open servo port {self.port_name}: {exc}") from exc
        if not opened:
            raise ServoBusError(f"cannot open servo port {self.port_name} at {self.baud} baud "
                                "(not a baud rate the SDK supports?)")

    def _init_servo(self, ident: int) -> None:
        model, why = self._ping(ident)
        if model is None:
            raise ServoBusError(f"servo id {ident} does not answer on {self.port_name} "
                                f"at {self.baud} baud ({why})", silent=True)
        if model not in AX_MODELS:
            raise ServoBusError(f"servo id {ident} is model {model}, not an AX-12A "
                                "(its control table differs)")
        self.models[ident] = model
        self._write_setting(ident, "torque enable", ADDR_TORQUE_ENABLE, 1, 1)
        self._write_setting(ident, "moving speed", ADDR_MOVING_SPEED, 2, 0)

    def _ping(self, ident: int) -> tuple[int | None, str]:
        """Model number of ``ident`` (None if it never answered) and the last failure's text."""
        why = ""
        for _ in range(PING_TRIES):
            try:
                model, result, error = self._ph.ping(self._port, ident)
            except IndexError:          # the SDK indexes a status packet without the model number:
                self._port.is_using = False     # a late reply to an earlier try answered the model read
                self._port.clearPort()
                why = "a status packet without the model number (a late reply)"
                continue
            if result == COMM_SUCCESS:
                self.errors[ident] = error
                return model, ""
            why = self._ph.getTxRxResult(result)
        return None, why

    def _write_setting(self, ident: int, what: str, addr: int, size: int, value: int) -> None:
        """Write one control-table value with its status packet, retried PING_TRIES times."""
        write = self._ph.write1ByteTxRx if size == 1 else self._ph.write2ByteTxRx
        for _ in range(PING_TRIES):
            result, error = write(self._port, ident, addr, value)
            if result == COMM_SUCCESS:
                self.errors[ident] = error
                return
        raise ServoBusError(f"servo id {ident}: {what} (address {addr}) failed "
                            f"({self._ph.getTxRxResult(result)})")

    def close(self, torque_off: bool = True) -> None:
        """Torque off (when the port still works; failures ignored), close the port."""
        if self._port is None:
            return
        if torque_off and self._port.is_open:
            for ident in self.ids:
                try:
                    self._port.is_using = False
                    self._ph.write1ByteTxRx(self._port, ident, ADDR_TORQUE_ENABLE, 0)
                except Exception:  # noqa: BLE001 (closing: nothing left to do about it)
                    pass
        self._close_port()

    def _close_port(self) -> None:
        try:
            if self._port is not None and self._port.is_open:
                self._port.closePort()
        except Exception:  # noqa: BLE001
            pass
        self._port = self._sync = None

    def __enter__(self):
        return self.open()

    def __exit__(self, *exc):
        self.close()

    # -- the loop's calls --------------------------------------------------------------
    def ticks_for(self, alpha: ArrayLike) -> np.ndarray:
        """Goal ticks (n,) int for tilts ``alpha`` (n,) rad; a non-finite alpha keeps its goal."""
        a = np.asarray(alpha, dtype=float).reshape(len(self.ids))
        a = np.clip(a, -self.limit_rad, self.limit_rad)
        raw = np.rint(self.zero_ticks + self.direction * a / RAD_PER_TICK)
        raw = np.where(np.isfinite(raw), raw, self._goal)
        return np.clip(raw, 0, TICKS_MAX).astype(int)

    def alpha_for(self, ticks: ArrayLike) -> np.ndarray:
        """Tilts (n,) rad for ticks (n,): the inverse of ``ticks_for`` within the limits."""
        return self.direction * (np.asarray(ticks, float) - self.zero_ticks) * RAD_PER_TICK

    def write_goals(self, alpha: ArrayLike) -> np.ndarray:
        """Send the goals for ``alpha`` (n,) rad in one SYNC_WRITE; returns the ticks sent."""
        self._require_open()
        ticks = self.ticks_for(alpha)
        self._goal = ticks
        self._sync.clearParam()
        for ident, t in zip(self.ids, ticks):
            self._sync.addParam(ident, [int(t) & 0xFF, int(t) >> 8])
        try:
            result = self._sync.txPacket()
        except Exception as exc:  # noqa: BLE001 (serial.SerialException, OSError)
            self._port.is_using = False  # the SDK leaves it set when the write raises
            self._write_failed("port", f"sync write: {exc}")
            return ticks
        if result != COMM_SUCCESS:
            self._write_failed("write", f"sync write: {self._ph.getTxRxResult(result)}")
        return ticks

    def _write_failed(self, what: str, text: str) -> None:
        self.write_failures += 1
        self.last_error = text
        self._fault(0, what, text)

    def _fault(self, ident: int, what: str, text: str) -> None:
        if self.on_fault is not None:
            self.on_fault(ident, what, text)

    def poll_positions(self) -> np.ndarray:
        """Read one servo's present position (round robin); the newest tilts (n,) rad.

        A servo not read yet is NaN. Every ``read_every``-th call reads; the others only
        return the newest values. Never raises after ``open()``: failures are counted.
        """
        self._require_open()
        self._calls += 1
        if (self._calls - 1) % self.read_every == 0:
            k = self._next
            self._next = (k + 1) % len(self.ids)
            self._read_one(k)
        return self._alpha.copy()

    def _read_one(self, k: int) -> None:
        ident = self.ids[k]
        try:
            ticks, result, error = self._ph.read2ByteTxRx(self._port, ident, ADDR_PRESENT_POSITION)
        except Exception as exc:  # noqa: BLE001 (port gone, short reply: never raise)
            self._port.is_using = False
            self._read_failed(ident, "port", f"servo id {ident}: read: {exc!r}")
            return
        if result != COMM_SUCCESS:
            self._read_failed(ident, _READ_FAULTS.get(result, "read"),
                              f"servo id {ident}: {self._ph.getTxRxResult(result)}")
            return
        self.errors[ident] = error
        self._alpha[k] = self.direction[k] * (ticks - self.zero_ticks[k]) * RAD_PER_TICK
        self.read_times[k] = time.monotonic()

    def _read_failed(self, ident: int, what: str, text: str) -> None:
        self.comm_failures[ident] += 1
        self.last_error = text
        self._fault(ident, what, text)

    def _require_open(self) -> None:
        if self._sync is None:
            raise RuntimeError("ServoBus is not open: call open() first")
