"""Companion <-> SITL over loopback MAVLink 2: autopilot link, thrust map, motion capture.

Each test opens its links on ephemeral loopback ports and bounds every wait.
"""
import math
import subprocess
import sys
import time

import numpy as np
import pytest

from tiltmrac.runtime.flight.autopilot import Autopilot, MavlinkAutopilot
from tiltmrac.runtime.flight.mocap import MocapReceiver
from tiltmrac.runtime.flight.thrust_map import ThrustMap
from tiltmrac.runtime.link.frames import wrap_angle
from tiltmrac.runtime.link.mavlink_link import mavlink, open_link
from tiltmrac.runtime.sitl.autopilot import VirtualAutopilot
from tiltmrac.runtime.sitl.mocap import VirtualGroundStation

COMPANION, AUTOPILOT, GROUND = (245, 191), (1, 1), (255, 190)
WAIT_S = 2.0
T_MAX = 10.0
RNG = np.random.default_rng(7)
F32_EPS = float(np.finfo(np.float32).eps)


def wait_for(fn, timeout=WAIT_S):
    """Call fn until it returns something truthy or timeout; returns the last value."""
    deadline = time.monotonic() + timeout
    while True:
        value = fn()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(0.001)


def link_pair(near_ids, far_ids, key=None):
    """(udpin link of near_ids accepting far_ids, udpout link of far_ids to it accepting near_ids)."""
    near = open_link("udpin:127.0.0.1:0", source_system=near_ids[0], source_component=near_ids[1],
                     allowed=[far_ids], signing_key=key, require_signing=key is not None)
    far = open_link(f"udpout:127.0.0.1:{near.address[1]}", source_system=far_ids[0], source_component=far_ids[1],
                    allowed=[near_ids], signing_key=key, require_signing=key is not None)
    return near, far


@pytest.fixture(params=[None, bytes(range(32))], ids=["unsigned", "signed"])
def autopilot_pair(request):
    """(MavlinkAutopilot on the companion, VirtualAutopilot of the SITL), quadratic thrust map."""
    comp, sitl = link_pair(COMPANION, AUTOPILOT, request.param)
    ap = MavlinkAutopilot(comp, ThrustMap(T_MAX, model="quadratic"), *AUTOPILOT)
    va = VirtualAutopilot(sitl, companion=COMPANION)
    yield ap, va
    comp.close()
    sitl.close()


def first_contact(ap, va, now=0.0):
    """The SITL speaks first (the companion's udpin learns its peer); returns after the companion has it."""
    va.send_state(now, np.zeros(3), np.zeros(3))
    assert wait_for(lambda: (ap.update(now), ap.attitude)[1] is not None)


# ------------------------------------------------------------------ attitude and heartbeat
def test_mavlink_autopilot_satisfies_the_protocol(autopilot_pair):
    assert isinstance(autopilot_pair[0], Autopilot)


def test_attitude_round_trip_in_our_frame(autopilot_pair):
    ap, va = autopilot_pair
    for k in range(20):
        euler = np.array([RNG.uniform(-3.1, 3.1), RNG.uniform(-1.5, 1.5), RNG.uniform(-3.1, 3.1)])
        omega = RNG.standard_normal(3)
        va.send_state(0.01 * k, euler, omega)
        assert wait_for(lambda k=k: (ap.update(5.0 + k), ap.attitude)[1].t == 5.0 + k)
        got = ap.attitude
        assert got.time_boot_ms == 10 * k
        np.testing.assert_allclose(wrap_angle(got.euler - euler), 0.0, atol=4 * F32_EPS * math.pi)
        np.testing.assert_allclose(got.omega, omega, rtol=2 * F32_EPS, atol=1e-12)


def test_heartbeat_age_and_armed_flag(autopilot_pair):
    ap, va = autopilot_pair
    assert ap.heartbeat_age(0.0) == math.inf
    va.armed = True
    va.send_state(100.0, np.zeros(3), np.zeros(3))    # the first send_state also sends HEARTBEAT
    assert wait_for(lambda: (ap.update(3.0), ap.last_heartbeat)[1] is not None)
    assert ap.heartbeat_age(3.5) == pytest.approx(0.5)
    assert ap.armed
    assert not va.heartbeat(100.5)                    # 1 Hz: not due yet
    assert va.heartbeat(101.0)


def test_out_of_order_attitude_is_ignored(autopilot_pair):
    ap, va = autopilot_pair
    first_contact(ap, va)
    sitl = va.link
    for t_ms, roll in ((500, 0.2), (400, 0.1)):       # the older one arrives last
        sitl.send(sitl.mav.attitude_encode(t_ms, roll, 0.0, 0.0, 0.0, 0.0, 0.0))
    assert wait_for(lambda: (ap.update(1.0), ap.ignored)[1] >= 1)
    assert ap.attitude.time_boot_ms == 500 and ap.attitude.euler[0] == pytest.approx(0.2)


# ------------------------------------------------------------------ thrusts
def received_controls(va, now):
    return wait_for(lambda: va.latest_controls(now)[0] is not None and va.latest_controls(now))


def test_thrusts_round_trip_to_the_virtual_motors(autopilot_pair):
    ap, va = autopilot_pair
    first_contact(ap, va)
    for k in range(10):
        T = RNG.uniform(0.0, T_MAX, 4)
        n_sent = ap.send_thrusts(T)
        assert wait_for(lambda k=k, n_sent=n_sent: np.array_equal(va.latest_controls(1.0 + k)[0], n_sent.astype(np.float32)))
        n_got, age = va.latest_controls(1.0 + k)
        assert age == 0.0
        np.testing.assert_allclose(ap.thrust_map.thrust(n_got), T, rtol=4 * F32_EPS, atol=4 * F32_EPS * T_MAX)


def test_linear_at_hover_commands_arrive_unchanged():
    comp, sitl = link_pair(COMPANION, AUTOPILOT)
    try:
        tm = ThrustMap(T_MAX, hover_fraction=0.5)
        ap, va = MavlinkAutopilot(comp, tm), VirtualAutopilot(sitl, companion=COMPANION)
        first_contact(ap, va)
        T = np.array([5.0, 2.0, 8.0, 0.0])
        ap.send_thrusts(T)
        n_got, _ = received_controls(va, 1.0)
        np.testing.assert_array_equal(n_got, tm.normalized(T).astype(np.float32))
    finally:
        comp.close()
        sitl.close()


def test_non_finite_thrust_never_reaches_the_wire(autopilot_pair):
    ap, va = autopilot_pair
    first_contact(ap, va)
    for bad in ([np.nan, 1.0, 1.0, 1.0], [1.0, np.inf, 1.0, 1.0]):
        with pytest.raises(ValueError, match="non-finite"):
            ap.send_thrusts(bad)
    with pytest.raises(ValueError, match="4 thrusts"):
        ap.send_thrusts([1.0, 2.0, 3.0])
    ap.send_heartbeat()                               # a packet that does go out, to know the link drained
    assert wait_for(lambda: (va.latest_controls(1.0), va.companion_heartbeat_age(1.0))[1] < math.inf)
    assert va.latest_controls(1.0) == (None, math.inf)


def test_sitl_takes_commands_only_from_the_companion_and_for_itself():
    """The SITL end bound here (udpin) so that two companion-side senders can reach it."""
    sitl = open_link("udpin:127.0.0.1:0", source_system=1, source_component=1,
                     allowed=[COMPANION, (245, 192)])             # let a second component past the link filter
    comp, other = (open_link(f"udpout:127.0.0.1:{sitl.address[1]}", source_system=245, source_component=c,
                             allowed=[AUTOPILOT]) for c in (191, 192))
    try:
        va = VirtualAutopilot(sitl, companion=COMPANION)
        other.send(other.mav.set_actuator_control_target_encode(0, 0, 1, 1, [0.9] * 8))
        comp.send(comp.mav.set_actuator_control_target_encode(0, 0, 2, 1, [0.8] * 8))    # to system 2
        comp.send(comp.mav.set_actuator_control_target_encode(0, 1, 1, 1, [0.7] * 8))    # group 1
        assert wait_for(lambda: (va.latest_controls(0.0), sum(va.dropped.values()))[1] >= 3)
        assert va.dropped == {"not_companion": 1, "not_for_us": 1, "group": 1}
        assert va.latest_controls(0.0) == (None, math.inf)
        comp.send(comp.mav.set_actuator_control_target_encode(0, 0, 1, 1, [0.5] * 4 + [0.0] * 4))
        n, _ = received_controls(va, 0.0)
        np.testing.assert_array_equal(n, [0.5] * 4)
    finally:
        for lk in (comp, sitl, other):
            lk.close()


# ------------------------------------------------------------------ thrust map
def test_linear_at_hover_is_the_tangent_of_the_quadratic_curve_at_hover():
    for hf in (0.3, 0.5, 0.8):
        tm, quad = ThrustMap(T_MAX, hf), ThrustMap(T_MAX, hf, "quadratic")
        assert tm.normalized(tm.T_hover) == pytest.approx(math.sqrt(hf))
        assert quad.normalized(tm.T_hover) == pytest.approx(math.sqrt(hf))
        slope_curve = 2.0 * T_MAX * math.sqrt(hf)                      # dT/dn of T_max n^2 at hover
        dT = 1e-3
        slope_map = (tm.normalized(tm.T_hover + dT) - tm.normalized(tm.T_hover - dT)) / (2 * dT)
        assert slope_map == pytest.approx(1.0 / slope_curve, rel=1e-9)
        d = np.linspace(-0.5, 0.5, 7) * min(tm.T_hover, T_MAX - tm.T_hover)  # unsaturated; error dT^2 / (4 T_h)
        np.testing.assert_allclose(tm.thrust(tm.normalized(tm.T_hover + d)) - (tm.T_hover + d),
                                   d ** 2 / (4 * tm.T_hover), atol=1e-12)


def test_quadratic_model_inverts_the_curve():
    quad = ThrustMap(T_MAX, model="quadratic")
    T = np.linspace(0.0, T_MAX, 11)
    np.testing.assert_allclose(quad.thrust(quad.normalized(T)), T, atol=1e-12)


def test_thrust_map_saturates_to_unit_interval():
    for model in ("linear-at-hover", "quadratic"):
        tm = ThrustMap(T_MAX, model=model)
        n = tm.normalized([-100.0, 1e6, -1e-9, 2 * T_MAX])
        np.testing.assert_array_equal(n, [0.0, 1.0, 0.0 if model == "quadratic" else n[2], 1.0])
        assert np.all((n >= 0.0) & (n <= 1.0))
        np.testing.assert_array_equal(tm.thrust([-0.5, 1.5]), [0.0, T_MAX])


def test_thrust_map_is_vectorized_and_nan_safe():
    tm = ThrustMap(T_MAX)
    assert tm.normalized(np.full((2, 4), 5.0)).shape == (2, 4)
    assert tm.thrust(np.full((3,), 0.5)).shape == (3,)
    for bad in (np.nan, [1.0, np.nan], np.inf, -np.inf):
        with pytest.raises(ValueError):
            tm.normalized(bad)
        with pytest.raises(ValueError):
            tm.thrust(bad)


@pytest.mark.parametrize("kw", [dict(T_max=0.0), dict(T_max=float("nan")), dict(T_max=5.0, hover_fraction=0.0),
                                dict(T_max=5.0, hover_fraction=1.5), dict(T_max=5.0, model="cubic")])
def test_thrust_map_rejects_bad_parameters(kw):
    with pytest.raises(ValueError):
        ThrustMap(**kw)


# ------------------------------------------------------------------ motion capture
@pytest.fixture
def mocap_pair():
    comp, ground = link_pair(COMPANION, GROUND)
    yield MocapReceiver(comp), VirtualGroundStation(ground)
    comp.close()
    ground.close()


def test_odometry_round_trip_in_our_frame(mocap_pair):
    rx, gs = mocap_pair
    p, v = np.array([1.5, -0.25, 2.0]), np.array([0.1, 0.2, -0.3])
    gs.send(0.0, 1_000_000, p, v)
    assert wait_for(lambda: rx.update(7.0))
    s = rx.latest
    assert (s.t_recv, s.t_usec) == (7.0, 1_000_000)
    np.testing.assert_allclose(s.position, p, rtol=F32_EPS)
    np.testing.assert_allclose(s.velocity, v, rtol=F32_EPS)


def test_odometry_without_velocity_gives_nan(mocap_pair):
    rx, gs = mocap_pair
    gs.send(0.0, 5, [0.0, 0.0, 1.0], [np.nan] * 3)
    assert wait_for(lambda: rx.update(1.0))
    assert np.all(np.isnan(rx.latest.velocity)) and rx.latest.position[2] == pytest.approx(1.0)


def test_older_odometry_is_ignored(mocap_pair):
    rx, gs = mocap_pair
    gs.send(0.0, 2000, [1.0, 0.0, 0.0], [0.0] * 3)
    gs.send(0.0, 1000, [9.0, 0.0, 0.0], [0.0] * 3)
    assert wait_for(lambda: (rx.update(1.0), rx.samples + rx.dropped["not_newer"])[1] >= 2)
    assert rx.latest.t_usec == 2000 and rx.latest.position[0] == 1.0


def test_odometry_body_frd_velocity_is_rotated(mocap_pair):
    """Velocity in MAV_FRAME_BODY_FRD with yaw 90 deg: body forward is north-east-down's east."""
    rx, gs = mocap_pair
    link = gs.link
    q = [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]       # yaw +90 deg about down
    nan21 = [float("nan")] + [0.0] * 20
    link.send(link.mav.odometry_encode(10, mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD, 0.0, 0.0, -1.0,
                                       q, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, nan21, nan21, 0, 0, 0))
    link.send(link.mav.odometry_encode(20, mavlink.MAV_FRAME_LOCAL_FRD, mavlink.MAV_FRAME_BODY_FRD, 0.0, 0.0, 0.0,
                                       q, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, nan21, nan21, 0, 0, 0))
    assert wait_for(lambda: (rx.update(1.0), rx.samples + rx.dropped["frame"])[1] >= 2)
    np.testing.assert_allclose(rx.latest.velocity, [0.0, -2.0, 0.0], atol=1e-6)     # east is -y in ours
    np.testing.assert_allclose(rx.latest.position, [0.0, 0.0, 1.0])
    assert rx.dropped["frame"] == 1


# ------------------------------------------------------------------ import hygiene
def test_runtime_links_never_import_sympy_or_casadi():
    code = ("import sys\n"
            "import tiltmrac.runtime.link.frames, tiltmrac.runtime.link.mavlink_link\n"
            "import tiltmrac.runtime.flight.thrust_map, tiltmrac.runtime.flight.autopilot\n"
            "import tiltmrac.runtime.flight.mocap, tiltmrac.runtime.sitl.autopilot, tiltmrac.runtime.sitl.mocap\n"
            "bad = [m for m in ('sympy', 'casadi') if m in sys.modules]\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


# ------------------------------------------------------------------ the attitude stream's period
def test_stream_period_is_the_mean_gap_over_its_window():
    from tiltmrac.runtime.flight.autopilot import StreamPeriod

    regular, capped, lossy = StreamPeriod(), StreamPeriod(), StreamPeriod()
    assert regular.period_s is None
    for k in range(300):                               # 2 s of a 150 Hz stream
        regular.note(k / 150)
        if k % 3 != 1:                                 # 100 Hz capped on a 150 Hz source: 6.7, 13.3, 6.7 ... ms
            capped.note(k / 150)
        if k != 250:                                   # one sample lost
            lossy.note(k / 150)
    assert regular.period_s == pytest.approx(1 / 150, rel=1e-9)
    assert capped.period_s == pytest.approx(0.010, rel=0.02)
    assert lossy.period_s == pytest.approx(1 / 150, rel=0.02)
    lossy.note(0.0)                                    # the autopilot restarted: its clock went back
    assert lossy.period_s is None


def test_a_capped_attitude_stream_is_not_taken_for_the_loops_rate(autopilot_pair):
    """PX4 forwarding a 150 Hz source at most at 100 Hz spaces the samples 6.7 and 13.3 ms apart: the
    companion must see 100 Hz (so the 150 Hz loop keeps its timer), not the 150 Hz of the short gaps."""
    ap, va = autopilot_pair
    first_contact(ap, va)
    def arrived(t):
        ap.update(t)
        return ap.attitude is not None and ap.attitude.time_boot_ms == int(t * 1000)

    for k in range(1, 120):
        if k % 3 == 1:
            continue
        va.send_state(k / 150, np.zeros(3), np.zeros(3))
        wait_for(lambda t=k / 150: arrived(t))
    assert ap.attitude_period_s == pytest.approx(0.010, rel=0.03)
