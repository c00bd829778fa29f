"""The SITL vehicle's virtual PX4 behind the uXRCE-DDS topics (docs/sitl-px4-dds.md).

``VirtualPx4`` is to ``SitlVehicle`` what ``VirtualAutopilot`` (runtime/sitl/autopilot.py) is:
``send_state(now, euler, omega)``, ``latest_controls(now)``, ``armed``, ``dropped``. Over DDS it
publishes and subscribes what PX4's uxrce_dds_client does (src/modules/uxrce_dds_client/
dds_topics.yaml of the release), with PX4's type names, QoS and versioned topic names, all from
the link's wire layer (runtime/link/px4_msgs.py, runtime/link/dds.py):

- out: VehicleAttitude, VehicleOdometry (/fmu/out/vehicle_odometry), VehicleStatus,
  VehicleCommandAck, TimesyncStatus; and VehicleAngularVelocity, which the stock
  dds_topics.yaml of 1.15 to 1.17 leaves commented out (an airframe's firmware adds it; the
  SITL publishes it unless ``angular_velocity=False``);
- in: OffboardControlMode, ActuatorMotors, ActuatorServos, VehicleCommand and VehicleOdometry
  on /fmu/in/vehicle_visual_odometry (counted, and taken as PX4's position estimate).

The offboard logic is commander's (runtime/sitl/px4_commander.py). Rates: PX4 copies each
/fmu/out topic at most once per ``publish_interval_s`` (below, per release); the SITL publishes
on that schedule from its 150 Hz periods, VehicleStatus at 2 Hz and on every change
(Commander.cpp), TimesyncStatus at 1 Hz (the client's session sync), every ack at once.
ActuatorServos drive the tilts (``tilt_goals``) when sitl runs with ``--tilts px4``.

Clocks: PX4's own is hrt, s since this object was made. Outgoing timestamps are in the agent's
clock, as the client's serializer adds the session's time offset (the agent host's Unix time,
``time.time()``); incoming ones are converted back the way PX4's deserializer does: 0 means
"now", anything else ``min(t - offset, now)`` in uint64 arithmetic.
"""
from __future__ import annotations

import collections
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from cyclonedds.sub import InvalidSample
from numpy.typing import ArrayLike

from ..link import dds
from ..link.frames import attitude_to_px4
from ..link.px4_msgs import MESSAGES, VERSIONS
from .px4_commander import COM_OF_LOSS_T_S, N_MOTORS, Commander, mode_name
from .px4_flight import LandDetector, Px4Flight

#: PX4's UXRCE_DDS_DOM_ID default: the DDS domain the client's agent joins
DEFAULT_DOMAIN = 0
#: the release the SITL speaks unless told (--px4-version): the newest, as configs/fly_sitl.toml
DEFAULT_PX4_VERSION = VERSIONS[-1]
#: s between two samples of an /fmu/out topic at most, where a release sets ``rate_limit`` in
#: dds_topics.yaml (PX4-Autopilot PR #24765; 1.15 and 1.16 have none: every topic at
#: dds.PX4_DEFAULT_OUT_PERIOD_S). 1.17: vehicle_status 5 Hz, timesync_status 10 Hz.
RATE_LIMITED_PERIOD_S = {"1.17": {"vehicle_status": 1 / 5.0, "timesync_status": 1 / 10.0}}
#: VehicleStatus: commander publishes it at 2 Hz and at once on a change (Commander.cpp)
STATUS_PERIOD_S = 0.5
#: TimesyncStatus: published at each session sync, every second (uxrce_dds_client.cpp)
TIMESYNC_PERIOD_S = 1.0
_U64 = 1 << 64
#: Hz: the fastest the SITL can publish (one sample per vehicle period, runtime/sitl/vehicle.py's rate)
MAX_STATE_RATE_HZ = 150.0


#: The /fmu/out topics that carry the vehicle's state (attitude and rates): a firmware built with
#: ``rate_limit`` on them in dds_topics.yaml publishes them faster than PX4's default (--state-rate-hz)
STATE_TOPICS = ("vehicle_attitude", "vehicle_angular_velocity", "vehicle_odometry")


def publish_interval_s(topic: str, px4_version: str, state_rate_hz: float | None = None) -> float:
    """The least time (s) between two samples PX4 ``px4_version`` publishes on /fmu/out ``topic``;
    state_rate_hz: the rate_limit (Hz) a firmware build sets on STATE_TOPICS (None: the release's)."""
    if state_rate_hz is not None and topic in STATE_TOPICS:
        return 1.0 / state_rate_hz
    return RATE_LIMITED_PERIOD_S.get(px4_version, {}).get(topic, dds.PX4_DEFAULT_OUT_PERIOD_S)


class VirtualPx4:
    """PX4 over DDS on ``domain`` for ``px4_version`` (a key of px4_msgs.MESSAGES).

    com_of_loss_t: COM_OF_LOSS_T (s). clock: the monotonic clock the vehicle passes as ``now``;
    epoch: the agent host's clock (s since 1970). angular_velocity: publish VehicleAngularVelocity.
    state_rate_hz: the rate_limit (Hz) of STATE_TOPICS in the firmware's dds_topics.yaml (None: the
    release's default, 100 Hz).
    """

    def __init__(self, px4_version: str, domain: int, com_of_loss_t: float = COM_OF_LOSS_T_S,
                 clock=time.monotonic, epoch=time.time, angular_velocity: bool = True,
                 state_rate_hz: float | None = None):
        self.version, self.domain = px4_version, int(domain)
        self.state_rate_hz = state_rate_hz
        self.t_first_output: float | None = None  # hrt s when PX4 first passed ActuatorMotors on
        self.types = MESSAGES[px4_version]
        self.commander = Commander(com_of_loss_t)
        self.t_boot, self.epoch = clock(), epoch
        #: agent time - PX4 time (us), the session's time offset (PX4's hrt is 0 at t_boot); synced
        #: again with every TimesyncStatus, as the client syncs its session every second
        self.offset_us = int(round(epoch() * 1e6))
        self.participant = dds.Participant(self.domain)             # loopback only (dds.LOOPBACK_CONFIG)
        try:
            self.writers = {name: self.participant.writer(name, px4_version, dds.px4_writer_qos())
                            for name in self._topics("out", angular_velocity)}
            self.readers = {name: self.participant.reader(name, px4_version, dds.px4_reader_qos(name))
                            for name in self._topics("in", angular_velocity)}
        except Exception:
            self.participant.close()
            raise
        self._next: dict[str, float] = {}        # topic -> s (hrt) of its next publication
        self._last_status: tuple[bool, int, bool] | None = None   # (armed, nav_state, failsafe) last published
        self._status_t = -math.inf               # hrt s of that publication
        self.received: collections.Counter = collections.Counter()      # topic -> samples taken
        self.published: collections.Counter = collections.Counter()     # topic -> samples written
        self.position: tuple[float, np.ndarray, np.ndarray] | None = None   # the newest visual odometry: (t, position (3,), velocity (3,)) NED
        self.stalled_until = -math.inf           # hrt s: no DDS traffic either way before it
        self.deaf_to: set[str] = set()           # topics the vehicle no longer hears (offboard-loss)
        self.flight: Px4Flight | None = None     # PX4's own controllers' stand-in (fly_with), None: motors idle
        self.detector: LandDetector | None = None   # PX4's land detector on the plant's truth (fly_with)
        self.plant: Callable[[], dict] | None = None   # () -> the plant's truth state (fly_with)
        self.flight_cpu = {"steps": 0, "total_s": 0.0, "max_s": 0.0}   # the stand-in's compute per period
        self.land_detector: Callable[[], bool] = lambda: True   # () -> whether the vehicle is on the ground (set by sitl)

    @classmethod
    def open(cls, px4_version: str | None = None, domain: int | None = None, com_of_loss_t: float | None = None,
             state_rate_hz: float | None = None, **kw: Any) -> VirtualPx4:
        """A VirtualPx4 with the defaults for what is None (DEFAULT_PX4_VERSION, DEFAULT_DOMAIN, PX4's
        COM_OF_LOSS_T), on the loopback DDS configuration (runtime/link/dds.py)."""
        check_options(px4_version, domain, com_of_loss_t, state_rate_hz)
        return cls(px4_version or DEFAULT_PX4_VERSION, DEFAULT_DOMAIN if domain is None else domain,
                   COM_OF_LOSS_T_S if com_of_loss_t is None else com_of_loss_t, state_rate_hz=state_rate_hz, **kw)

    def fly_with(self, flight: Px4Flight, detector: LandDetector, plant: Callable[[], dict]) -> None:
        """Let PX4 fly the vehicle itself in its own modes (runtime/sitl/px4_flight.py): flight stands in
        for its controllers, detector is its land detector, both on plant() (the plant's truth state:
        q (6,), u (6,), alpha, alpha_dot, T (4,))."""
        self.flight, self.detector, self.plant = flight, detector, plant

    @property
    def flies_itself(self) -> bool:
        """Whether PX4 flies the vehicle with its own controllers now (the commander's flies_itself)."""
        return self.flight is not None and self.commander.flies_itself()

    def describe(self) -> str:
        """One line: what this virtual PX4 speaks, and where."""
        rate = publish_interval_s("vehicle_attitude", self.version, self.state_rate_hz)
        return (f"PX4 {self.version} on uXRCE-DDS topics, domain {self.domain}, "
                f"COM_OF_LOSS_T {self.commander.com_of_loss_t:g} s, attitude at {1.0 / rate:g} Hz")

    def summary(self) -> dict:
        """The run's facts for sitl's final line: the offboard transitions (t: s on PX4's clock, and
        t_mission: s since PX4 first passed the companion's thrust on), samples in and out, drops."""
        t0 = self.t_first_output
        events = [{**e, "t": round(e["t"], 4), "t_mission": None if t0 is None else round(e["t"] - t0, 3)}
                  for e in self.events]
        return {"px4_version": self.version, "domain": self.domain, "com_of_loss_t": self.commander.com_of_loss_t,
                "armed": self.armed, "nav_state": int(self.commander.nav_state), "events": events,
                "received": dict(self.received), "published": dict(self.published), "dropped": dict(self.dropped),
                "visual_odometry": self.commander.visual_odometry, "own_flight": self._own_flight_summary()}

    def _own_flight_summary(self) -> dict | None:
        """What PX4's stand-in flew (engagements with t_mission: s since PX4 first passed thrust on,
        and the nav_state's name), and its compute per period (us)."""
        if self.flight is None:
            return None
        t0, out = self.t_first_output, self.flight.summary()
        out["engagements"] = [{**e, "nav_state": mode_name(e["nav_state"]),
                               "t_mission": None if t0 is None else round(e["t"] - t0, 3)}
                              for e in out["engagements"]]
        c = self.flight_cpu
        out["cpu_mean_us"] = round(1e6 * c["total_s"] / c["steps"], 1) if c["steps"] else None
        out["cpu_max_us"] = round(1e6 * c["max_s"], 1)
        return out

    @staticmethod
    def _topics(direction, angular_velocity):
        """PX4's topic names of direction ("in" or "out"), without vehicle_angular_velocity unless asked."""
        return tuple(n for n, tp in dds.TOPICS.items()
                     if tp.direction == direction and (angular_velocity or n != "vehicle_angular_velocity"))

    # ------------------------------------------------------------------ the VirtualAutopilot interface
    @property
    def armed(self) -> bool:
        return self.commander.armed

    @property
    def dropped(self) -> collections.Counter:
        """reason -> count: the commander's (motors not armed, ...) and the link's (stalled, not heard)."""
        return self.commander.dropped

    @property
    def events(self) -> list[dict]:
        return self.commander.events

    def hrt(self, now: float) -> float:
        """PX4's clock (s since boot) at the vehicle's ``now``."""
        return now - self.t_boot

    def latest_controls(self, now: float) -> tuple[np.ndarray | None, float]:
        """Take every DDS sample; (the motors' normalized commands (4,) in [0, 1], 0 s) or (None, inf)
        before PX4 first passed the companion's ActuatorMotors on. PX4 drives its outputs every cycle,
        so the output is never stale: COM_OF_LOSS_T is the timeout. In a mode PX4 flies itself (after
        PX4 passed thrust on: a vehicle in flight) the stand-in's commands (fly_with); disarmed, idle."""
        t = self.hrt(now)
        self.commander.set_landed(self.land_detector())
        self._take(t)
        state = None if self.plant is None else self.plant()
        if state is not None and self.detector is not None:
            q, u = state["q"], state["u"]
            self.commander.on_land_detector(t, self.detector.update(t, float(q[2]), float(u[2])))
        out = self.commander.motor_output(t)
        if out is None:
            return None, math.inf
        if self.t_first_output is None:
            self.t_first_output = t
        if self.flight is not None and state is not None:
            out = self._own_flight(t, out, state)
        return out, 0.0

    def _own_flight(self, t: float, out: np.ndarray, state: dict) -> np.ndarray:
        """The stand-in's commands (4,) while PX4 flies itself, else out (the stand-in released)."""
        assert self.flight is not None
        c = self.commander
        if not c.flies_itself():
            self.flight.release()
            return out
        t_cpu = time.perf_counter()
        n = self.flight.step(t, c.nav_state, c.has_position(t), state)
        dt = time.perf_counter() - t_cpu
        cpu = self.flight_cpu
        cpu["steps"] += 1
        cpu["total_s"] += dt
        cpu["max_s"] = max(cpu["max_s"], dt)
        return n

    def send_state(self, now: float, euler: ArrayLike, omega: ArrayLike) -> None:
        """Publish PX4's state of tiltmrac's euler (3,) rad and omega (3,) rad/s, each topic on its schedule."""
        t = self.hrt(now)
        if t < self.stalled_until:
            return
        q_frd_ned, w_frd = attitude_to_px4(euler, omega)                  # FRD body -> NED, as PX4's
        quat, rates = [float(x) for x in q_frd_ned], [float(x) for x in w_frd]
        us = self._stamp(t)
        T = self.types
        if self._due("vehicle_attitude", t):
            self._write("vehicle_attitude", T["VehicleAttitude"](timestamp=us, timestamp_sample=us, q=quat))
        if "vehicle_angular_velocity" in self.writers and self._due("vehicle_angular_velocity", t):
            self._write("vehicle_angular_velocity", T["VehicleAngularVelocity"](
                timestamp=us, timestamp_sample=us, xyz=rates))
        if self._due("vehicle_odometry", t):
            self._write("vehicle_odometry", self._odometry(t, us, quat, rates))
        self._status(t, us)
        if self._due("timesync_status", t, TIMESYNC_PERIOD_S):
            self.offset_us = int(round(self.epoch() * 1e6 - t * 1e6))      # the session's sync
            us = self._stamp(t)
            self._write("timesync_status", T["TimesyncStatus"](
                timestamp=us, source_protocol=T["TimesyncStatus"].SOURCE_PROTOCOL_DDS, remote_timestamp=us,
                observed_offset=-self.offset_us, estimated_offset=-self.offset_us, round_trip_time=0))

    def tilt_goals(self, limit_rad: float) -> np.ndarray | None:
        """The tilts (4,) rad PX4's outputs command from ActuatorServos: control x limit_rad (the airframe
        maps -1..1 of the output to -limit..+limit), or None before PX4 passed any on."""
        n = self.commander.servo_output()
        return None if n is None else n * float(limit_rad)

    # ------------------------------------------------------------------ faults
    def stall(self, now: float, seconds: float) -> None:
        """No DDS traffic either way for ``seconds`` from now (a stalled agent or serial link): what the
        companion writes meanwhile is lost, and PX4 publishes nothing."""
        self.stalled_until = self.hrt(now) + float(seconds)

    def stop_hearing(self, topic: str) -> None:
        """The vehicle no longer hears ``topic`` (offboard-loss: "offboard_control_mode")."""
        self.deaf_to.add(topic)

    def raise_link_priority(self) -> dict[str, str]:
        """Cyclone's data-path threads at the vehicle's real-time priority (dds.raise_data_path_priority):
        real PX4 takes a command on its own schedule, not when a busy companion computer's kernel
        gets round to it; what each got."""
        return dds.raise_data_path_priority()

    def close(self) -> None:
        """Delete the participant (its readers and writers go with it); idempotent."""
        self.participant.close()

    # ------------------------------------------------------------------ internals
    def _stamp(self, t: float) -> int:
        """PX4's hrt t (s) as an outgoing timestamp (us, agent time)."""
        return int(round(t * 1e6)) + self.offset_us

    def _rx_time(self, t: float, stamp: int) -> float:
        """An incoming timestamp (us, agent time) as PX4's deserializer reads it: hrt s."""
        now_us = int(round(t * 1e6))
        if stamp == 0:
            return t
        return min((int(stamp) - self.offset_us) % _U64, now_us) / 1e6

    def _due(self, topic: str, t: float, period: float | None = None) -> bool:
        """Whether ``topic`` may be published at t: PX4's interval (dds.py), or ``period`` if longer."""
        interval = max(publish_interval_s(topic, self.version, self.state_rate_hz), period or 0.0)
        nxt = self._next.get(topic, -math.inf)
        if t < nxt:
            return False
        self._next[topic] = t + interval if t - nxt > interval else nxt + interval
        return True

    def _write(self, topic, sample) -> None:
        self.writers[topic].write(sample)
        self.published[topic] += 1

    def _status(self, t, us) -> None:
        """VehicleStatus every STATUS_PERIOD_S and on a change, never twice within PX4's interval (a
        change waits for it, as uORB's interval holds the newest sample back)."""
        c = self.commander
        VS = self.types["VehicleStatus"]
        key = (c.armed, c.nav_state, c.failsafe)
        since = t - self._status_t
        if since < publish_interval_s("vehicle_status", self.version):
            return
        if key == self._last_status and since < STATUS_PERIOD_S:
            return
        self._last_status, self._status_t = key, t
        self._write("vehicle_status", VS(
            timestamp=us, arming_state=VS.ARMING_STATE_ARMED if c.armed else VS.ARMING_STATE_DISARMED,
            nav_state=c.nav_state, nav_state_user_intention=c.user_mode, nav_state_timestamp=self._stamp(c.mode_t),
            failsafe=c.failsafe, system_id=c.system_id, component_id=c.component_id,
            vehicle_type=1,                      # VEHICLE_TYPE_ROTARY_WING of VehicleStatus.msg
            pre_flight_checks_pass=True, power_input_valid=True))

    def _odometry(self, t, us, quat, rates):
        """/fmu/out/vehicle_odometry: PX4's estimate; position and velocity only while it has one."""
        VO = self.types["VehicleOdometry"]
        pos = vel = [math.nan] * 3
        if self.position is not None and self.commander.has_position(t):
            pos, vel = list(self.position[1]), list(self.position[2])
        return VO(timestamp=us, timestamp_sample=us, pose_frame=VO.POSE_FRAME_NED, position=pos, q=quat,
                  velocity_frame=VO.VELOCITY_FRAME_NED, velocity=vel, angular_velocity=[float(x) for x in rates])

    def _take(self, t: float) -> None:
        """Take every reader's samples and hand them to the commander (or drop them while stalled)."""
        for topic, reader in self.readers.items():
            for sample in reader.take(N=64):
                if not isinstance(sample, InvalidSample):       # a writer's dispose or unregister: no data
                    self._on_sample(t, topic, sample)

    def _on_sample(self, t, topic, s) -> None:
        if t < self.stalled_until:
            self.dropped["dds_stalled"] += 1
            return
        if topic in self.deaf_to:
            self.dropped[f"{topic}_not_heard"] += 1
            return
        self.received[topic] += 1
        c, rx = self.commander, self._rx_time(t, getattr(s, "timestamp", 0))
        if topic == "offboard_control_mode":
            c.on_offboard_control_mode(rx, position=s.position, velocity=s.velocity, acceleration=s.acceleration,
                                       attitude=s.attitude, body_rate=s.body_rate,
                                       thrust_and_torque=s.thrust_and_torque, direct_actuator=s.direct_actuator)
        elif topic == "actuator_motors":
            if all(math.isnan(x) for x in s.control[:N_MOTORS]):
                self.received["actuator_motors_all_nan"] += 1          # the companion's "disarmed" (a stop)
            c.on_actuator_motors(t, list(s.control))
        elif topic == "actuator_servos":
            c.on_actuator_servos(t, list(s.control))
        elif topic == "vehicle_command":
            ack = c.on_command(t, s.command, s.param1, s.param2, s.target_system, s.target_component,
                               s.source_system, s.source_component)
            if ack is not None:
                self._write("vehicle_command_ack", self.types["VehicleCommandAck"](
                    timestamp=self._stamp(ack.t), command=ack.command, result=ack.result,
                    target_system=ack.target_system, target_component=ack.target_component))
        elif topic == "vehicle_visual_odometry":
            c.on_visual_odometry(t)
            self.position = (t, np.asarray(s.position, float), np.asarray(s.velocity, float))


def check_options(px4_version: str | None = None, domain: int | None = None,
                  com_of_loss_t: float | None = None, state_rate_hz: float | None = None) -> None:
    """Raise ValueError (one line naming the option) for a px4_version, DDS domain, COM_OF_LOSS_T or
    state rate the virtual PX4 cannot take; None is the default and always fine."""
    checks: tuple[tuple[str, Any, Callable[[Any], Any]], ...] = (
        ("--px4-version", px4_version, dds.check_version), ("--dds-domain", domain, dds.check_domain))
    for option, value, check in checks:
        if value is not None:
            try:
                check(value)
            except ValueError as err:
                raise ValueError(f"{option} {value!r}: {err}") from None
    if com_of_loss_t is not None and not (math.isfinite(com_of_loss_t) and com_of_loss_t > 0):
        raise ValueError(f"--com-of-loss-t {com_of_loss_t!r}: must be a positive number of seconds")
    if state_rate_hz is not None and not (math.isfinite(state_rate_hz) and 0 < state_rate_hz <= MAX_STATE_RATE_HZ):
        raise ValueError(f"--state-rate-hz {state_rate_hz!r}: must be a rate in (0, {MAX_STATE_RATE_HZ:g}] Hz "
                         "(the SITL publishes from its own 150 Hz periods)")
