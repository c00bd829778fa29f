"""The DDS side of the PX4 uXRCE-DDS link: configuration, participant, QoS and topic names (docs/px4-dds.md).

Both ends of a DDS flight use this module: the companion's link (runtime/flight/px4_dds.py) and the
SITL vehicle that stands in for PX4 (runtime/sitl). What PX4 does is read from PX4-Autopilot's
``src/modules/uxrce_dds_client``:

- topic names (utilities.hpp ``generate_topic_name``): ``rt/fmu/in/<name>`` for what PX4 reads,
  ``rt/fmu/out/<name>`` for what it writes; from 1.16 a message whose MESSAGE_VERSION N is not 0
  is on ``<name>_v<N>`` (``getVersionedTopicName``; px4_msgs' VehicleStatus is version 1 in 1.16
  and 1.17, so ``rt/fmu/out/vehicle_status_v1``);
- PX4's readers on /fmu/in (``create_data_reader``): best-effort, volatile, keep-last with depth
  twice the uORB queue length of the topic (dds_topics.h.em, ``orb_get_queue_size() * 2``);
- PX4's writers on /fmu/out (``create_data_writer``): best-effort, transient-local, keep-last
  (the client asks for depth 0, i.e. the agent's default; depth does not enter QoS matching);
- PX4 publishes an /fmu/out topic at most every ``rate_limit`` of dds_topics.yaml, or every
  UXRCE_DEFAULT_POLL_INTERVAL_MS = 10 ms (100 Hz) when the topic has none.

The companion's writers are best-effort, volatile, keep-last 1 (a best-effort volatile writer is
what PX4's best-effort volatile readers accept); its readers best-effort, volatile, keep-last ``STATE_READER_DEPTH``
(a volatile reader matches PX4's transient-local writers: requested durability <= offered).
Every writer and reader asks for XCDR1, the encoding of PX4's micro-CDR and of the agent.

Discovery: by default Cyclone DDS multicasts on every interface. ``LOOPBACK_CONFIG`` keeps it on
127.0.0.1 (unicast, peers listed); it is the default of the SITL vehicle and of the tests. A user
flying a real vehicle gives their own Cyclone XML or a ``file://`` URI (``[autopilot] dds_config``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from cyclonedds.core import InstanceState, Policy, Qos, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.internal import InvalidSample
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ..core.realtime import RT_PRIORITY, raise_priority, threads_named
from .dds_config import DOMAIN_IDS, LOOPBACK_CONFIG  # noqa: F401  (re-exported)
from .px4_msgs import MESSAGES, VERSIONS

DIRECTIONS = ("in", "out")      # in: PX4 reads (the companion writes); out: PX4 writes


@dataclass(frozen=True)
class Px4Topic:
    """One topic of PX4's bridge: its direction, its message (px4_msgs name), the uORB queue length
    PX4 sizes its reader with (/fmu/in only; the message's ORB_QUEUE_LENGTH, 1 when it has none)."""
    direction: str
    message: str
    orb_queue: int = 1


#: the topics of the link, by PX4's short name (PX4-Autopilot dds_topics.yaml, 1.15 to 1.17)
TOPICS: dict[str, Px4Topic] = {
    "offboard_control_mode": Px4Topic("in", "OffboardControlMode"),
    "actuator_motors": Px4Topic("in", "ActuatorMotors"),
    "actuator_servos": Px4Topic("in", "ActuatorServos"),
    "vehicle_command": Px4Topic("in", "VehicleCommand", MESSAGES["1.15"]["VehicleCommand"].ORB_QUEUE_LENGTH),
    "vehicle_visual_odometry": Px4Topic("in", "VehicleOdometry"),
    "vehicle_command_ack": Px4Topic("out", "VehicleCommandAck"),
    "vehicle_status": Px4Topic("out", "VehicleStatus"),
    "vehicle_attitude": Px4Topic("out", "VehicleAttitude"),
    # commented out in PX4's default dds_topics.yaml: the firmware must enable it (docs/px4-dds.md)
    "vehicle_angular_velocity": Px4Topic("out", "VehicleAngularVelocity"),
    "vehicle_odometry": Px4Topic("out", "VehicleOdometry"),
    "timesync_status": Px4Topic("out", "TimesyncStatus"),
}

#: PX4's publishing interval of an /fmu/out topic without rate_limit (dds_topics.h.em), s
PX4_DEFAULT_OUT_PERIOD_S = 0.010


def check_version(px4_version: str) -> str:
    """px4_version if it is one of VERSIONS, else ValueError naming the ones there are."""
    if px4_version not in VERSIONS:
        raise ValueError(f"PX4 version {px4_version!r} is not one of {', '.join(VERSIONS)}")
    return px4_version


def message_type(name: str, px4_version: str) -> Any:
    """The px4_msgs class carried by topic `name` (a key of TOPICS) in release px4_version."""
    return MESSAGES[check_version(px4_version)][TOPICS[name].message]


def topic(name: str, direction: str, px4_version: str) -> str:
    """The DDS topic name of PX4 topic `name` ("in" or "out") at px4_version, e.g. "rt/fmu/out/vehicle_status_v1".

    ValueError for an unknown name, a direction that is not the topic's, or an unknown version.
    """
    if name not in TOPICS:
        raise ValueError(f"{name!r} is not a topic of the PX4 link ({', '.join(TOPICS)})")
    if direction != TOPICS[name].direction:
        raise ValueError(f"{name!r} is an /fmu/{TOPICS[name].direction} topic, not /fmu/{direction}")
    version = message_type(name, px4_version).MESSAGE_VERSION
    suffix = f"_v{version}" if version else ""
    return f"rt/fmu/{direction}/{name}{suffix}"


def _qos(durability, depth: int) -> Qos:
    return Qos(Policy.Reliability.BestEffort, durability, Policy.History.KeepLast(depth),
               Policy.DataRepresentation(use_cdrv0_representation=True))


def px4_reader_qos(name: str) -> Qos:
    """The QoS of PX4's reader of /fmu/in topic `name`: best-effort, volatile, keep-last 2 x uORB queue."""
    return _qos(Policy.Durability.Volatile, 2 * TOPICS[name].orb_queue)


def px4_writer_qos() -> Qos:
    """The QoS of PX4's writers on /fmu/out: best-effort, transient-local, keep-last."""
    return _qos(Policy.Durability.TransientLocal, 1)


def companion_writer_qos() -> Qos:
    """The companion's writers on /fmu/in: best-effort, volatile, keep-last 1 (only the newest matters)."""
    return _qos(Policy.Durability.Volatile, 1)


#: History depth of the companion's readers of PX4's state topics: ROS 2's sensor-data QoS
#: (rclcpp SensorDataQoS, depth 5). With keep-last 1 a sample that arrived while a cycle ran late
#: was overwritten unread; the loop's measure of the VehicleAttitude stream then lengthened past
#: its sync tolerance and the cycles fell back to their timer (runtime/flight/runner.py): 342 of
#: 1,841 cycles synced in a flight on a busy machine, which then lost the vehicle.
STATE_READER_DEPTH = 5


def companion_reader_qos(depth: int = STATE_READER_DEPTH) -> Qos:
    """The companion's readers on /fmu/out: best-effort, volatile, keep-last depth."""
    return _qos(Policy.Durability.Volatile, depth)


def check_domain(domain_id: int) -> int:
    """domain_id if it is a DDS domain id Cyclone can map to ports (0..232), else ValueError."""
    if not isinstance(domain_id, int) or isinstance(domain_id, bool) or domain_id not in DOMAIN_IDS:
        raise ValueError(f"DDS domain id {domain_id!r} is not an integer in 0..{DOMAIN_IDS[-1]}")
    return domain_id


#: the Domains of this process: Cyclone allows one per domain id, shared by its participants
_DOMAINS: dict[int, list] = {}          # domain id -> [Domain, config, participants using it]


def _acquire_domain(domain_id: int, config: str) -> None:
    entry = _DOMAINS.get(domain_id)
    if entry is None:
        _DOMAINS[domain_id] = [Domain(domain_id, config), config, 1]
    elif entry[1] != config:
        raise ValueError(f"DDS domain {domain_id} is already open in this process with another configuration")
    else:
        entry[2] += 1


def _release_domain(domain_id: int) -> None:
    entry = _DOMAINS[domain_id]
    entry[2] -= 1
    if entry[2] == 0:
        del _DOMAINS[domain_id]
        entry[0].__del__()          # dds_delete: the library's own (idempotent) way to end an entity


class Participant:
    """A DomainParticipant on domain_id configured by dds_config (Cyclone XML or a URI; default LOOPBACK_CONFIG).

    The configuration is given to the domain itself, so it holds whatever the environment's
    CYCLONEDDS_URI says. Cyclone has one Domain per id and process: participants of one process
    on one domain share it (and must agree on its configuration); close() ends this participant
    and every reader and writer on it, and the domain with its last participant.
    """

    def __init__(self, domain_id: int, dds_config: str | None = None):
        self.domain_id = check_domain(domain_id)
        self.config = LOOPBACK_CONFIG if dds_config is None else dds_config
        _acquire_domain(self.domain_id, self.config)
        try:
            self.participant: DomainParticipant | None = DomainParticipant(self.domain_id)
        except Exception:
            _release_domain(self.domain_id)
            raise
        self._topics: dict[tuple[str, str, str], Topic] = {}

    @property
    def live(self) -> DomainParticipant:
        """The DomainParticipant; RuntimeError once closed (a closed participant makes no entities)."""
        if self.participant is None:
            raise RuntimeError(f"DDS participant on domain {self.domain_id} is closed")
        return self.participant

    def topic(self, name: str, direction: str, px4_version: str) -> Topic:
        """The Topic of PX4 topic `name` at px4_version on this participant (made once, then reused)."""
        key = (name, direction, px4_version)
        if key not in self._topics:
            self._topics[key] = Topic(self.live, topic(name, direction, px4_version),
                                      message_type(name, px4_version))
        return self._topics[key]

    def writer(self, name: str, px4_version: str, qos: Qos) -> DataWriter:
        """A DataWriter with qos on PX4 topic `name` (its own direction) at px4_version."""
        return DataWriter(self.live, self.topic(name, TOPICS[name].direction, px4_version), qos)

    def reader(self, name: str, px4_version: str, qos: Qos) -> DataReader:
        """A DataReader with qos on PX4 topic `name` (its own direction) at px4_version."""
        return DataReader(self.live, self.topic(name, TOPICS[name].direction, px4_version), qos)

    def close(self) -> None:
        """Delete the participant and its entities (idempotent); the domain goes with its last participant."""
        if self.participant is None:
            return
        self._topics = {}
        self.participant.__del__()
        self.participant = None
        _release_domain(self.domain_id)


#: Cyclone DDS's threads that carry a sample from the socket into a reader's history: the receive
#: thread(s) and the user-data delivery queue (thread names of libddsc 11).
DATA_PATH_THREADS = ("recv", "recvUC", "recvMC", "dq.user")


def raise_data_path_priority(priority: int = RT_PRIORITY) -> dict[str, str]:
    """Give Cyclone's data-path threads of this process real-time scheduling (``raise_priority``);
    thread name -> what it got. Called by the real-time loops once their participant exists.

    Why: Cyclone delivers a sample on its own threads, at ordinary priority. On a busy machine
    those wait behind every other process while the loop, at SCHED_FIFO, waits for the sample:
    flights over DDS saw the VehicleAttitude stream arrive late and in bursts and lost the
    vehicle, where the MAVLink link, read by the loop's own thread, did not."""
    return {f"{name} {tid}": raise_priority(priority, tid)
            for name, tids in threads_named(DATA_PATH_THREADS).items() for tid in tids}


def take(reader: DataReader, n: int = 64) -> list:
    """Up to n samples taken from reader, the data only: the "invalid" samples by which DDS tells that
    a writer went away or disposed an instance carry no message, and are dropped here."""
    return [s for s in reader.take(N=n) if not isinstance(s, InvalidSample)]


def readable_waitset(participant: Participant, reader: DataReader) -> WaitSet:
    """A WaitSet that wakes when reader holds a sample not yet read (wait(timeout) > 0)."""
    ws = WaitSet(participant.live)
    ws.attach(ReadCondition(reader, SampleState.NotRead | ViewState.Any | InstanceState.Any))
    return ws


def seconds(s: float) -> int:
    """s seconds as a Cyclone duration (ns)."""
    return duration(seconds=s)
