"""Scenario files (runtime/mission/scenario.py, docs/simulation.md): the loader names every bad key
and value, overrides land where they say, and scenarios/paper_cart.toml is the paper's test."""
import copy
import json
import math
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

from tiltmrac.runtime import params as P
from tiltmrac.runtime.core.geometry import frame_properties
from tiltmrac.runtime.mission import scenario as S
from tiltmrac.runtime.mission.reference import minimum_jerk, paper_mission

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper_cart.toml"
LOCKED = "locked" in P.ALLOCS          # alloc "locked" arrives with the locked-tilt allocation
LAWS = [law for law in S.LAWS if LOCKED or law != "locked"]


@pytest.fixture(scope="module")
def raw():
    with open(PAPER, "rb") as f:
        return tomllib.load(f)


@pytest.fixture(scope="module")
def paper():
    return S.load(PAPER)


def reject(overrides, key, reason):
    with pytest.raises(S.ScenarioError) as info:
        S.load(PAPER, overrides)
    assert info.value.key == key, str(info.value)
    assert reason in info.value.reason, str(info.value)
    assert key in str(info.value)
    return info.value


# ------------------------------------------------------------------ the paper's file

def test_paper_file_loads(paper):
    assert paper.name == "paper_cart" and paper.duration_s == 30.0 and paper.seed == 1
    assert paper.path == str(PAPER) and paper.overrides == ()
    assert paper.law == "crmrac" and paper.substeps == 8
    assert paper.plant["rate_hz"] == 1200.0 and paper.controller["rate_hz"] == 150.0
    assert paper.sensors["mocap_rate_hz"] == 150.0 and paper.sensors["position_noise_m"] == 1e-3
    assert paper.cart["mass"] == 6.2 and paper.vehicle["mass"] == 2.0
    assert paper.vehicle["inertia"].shape == (3, 3) and paper.vehicle["r_C"].shape == (3,)
    assert paper.waypoints["r"].shape == (6, 3)


def test_paper_controller_is_configs_paper_with_blade_averaged_J(paper):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", P.ParameterWarning)
        config = P.load(ROOT / "configs" / "paper.toml")
        ours = paper.controller_params()
    J = config["J"]
    assert np.array_equal(ours["J"], [(J[0] + J[1]) / 2, (J[0] + J[1]) / 2, J[2]])
    assert ours["dt"] == pytest.approx(config["dt"], rel=1e-15)
    for name in P.FIELDS:
        if name not in ("J", "dt"):
            assert np.array_equal(ours[name], config[name]), name


def test_paper_reference_is_the_section_vi_mission(paper):
    t = np.linspace(-1.0, 31.0, 3201)
    ours, theirs = paper.reference(t), paper_mission(t)
    assert set(ours) == set(theirs)
    for name in ours:
        np.testing.assert_allclose(ours[name], theirs[name], rtol=0, atol=1e-15, err_msg=name)
    one = paper.reference(10.1)
    assert one["r"].shape == (3,) and isinstance(one["theta"], float)


def test_paper_rope_becomes_taut_near_10_1_s_along_the_reference(paper):
    """Recompute the taut time from the file's numbers: the attachment follows the
    reference exactly (roll 0, pitch and yaw of the reference), the cart stays put."""
    t = np.arange(0.0, 30.0, 1e-4)
    ref = paper.reference(t)
    th, ps = ref["theta"], ref["psi"]
    a = paper.rope["attach_body"]
    # R = Rz(psi) Ry(theta) applied to a (roll 0)
    ax = np.cos(th) * a[0] + np.sin(th) * a[2]
    az = -np.sin(th) * a[0] + np.cos(th) * a[2]
    attach = ref["r"] + np.stack([np.cos(ps) * ax - np.sin(ps) * a[1], np.sin(ps) * ax + np.cos(ps) * a[1],
                                  az], axis=1)
    hitch = np.array([*paper.cart["position"], paper.cart["hitch_height"]])
    d = np.linalg.norm(hitch - attach, axis=1)
    assert d[0] < paper.rope["length"] - 0.3                     # slack at t = 0
    t_taut = t[np.argmax(d >= paper.rope["length"])]
    assert abs(t_taut - 10.10) < 0.005, t_taut
    # the comment's arithmetic: tau = 3.1 / 8 on the 2 m leg
    s, _, _ = minimum_jerk(3.1 / 8)
    x_attach = -2.0 * float(s) + a[0]
    L = math.hypot(paper.cart["position"][0] - x_attach, 1.0 + a[2] - paper.cart["hitch_height"])
    assert L == pytest.approx(paper.rope["length"], abs=5e-4)


def test_paper_rope_stiffness_and_damping_follow_the_comments(paper):
    rope, mu = paper.rope, 2.0 * 6.2 / 8.2
    assert rope["stiffness"] == pytest.approx(6000.0 / rope["length"], rel=1e-3)     # EA / L
    zeta = rope["damping"] / (2.0 * math.sqrt(rope["stiffness"] * mu))
    assert 0.1 <= zeta <= 0.2 and zeta == pytest.approx(0.15, abs=0.005)


# The mass budget of the file's comments: (mass kg, position m, own central inertia diag kg m^2).
def _budget():
    items = []
    for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
        x = 0.20 * sx
        items += [(0.040, (x, 0.15 * sy, 0.05), None), (0.060, (x, 0.15 * sy, 0.05), None),
                  (0.055, (x, 0.115 * sy, 0.02), None), (0.025, (x, 0.07 * sy, 0.0), None)]

    def box(m, a, b, c):
        return np.array([b * b + c * c, a * a + c * c, a * a + b * b]) * m / 12

    items += [(0.080, (0.20, 0, 0), np.array([6e-4, 0, 6e-4])), (0.080, (-0.20, 0, 0), np.array([6e-4, 0, 6e-4])),
              (0.240, (0, 0, 0), box(0.240, 0.44, 0.10, 0.0)),
              (0.500, (0.010, 0, -0.055), box(0.5, 0.155, 0.048, 0.035)),
              (0.040, (0.22, 0, -0.03), None),
              (0.340, (0, 0, 0.010), box(0.34, 0.20, 0.08, 0.04))]
    return items


def test_paper_true_vehicle_is_the_mass_budget(paper):
    items = _budget()
    m = sum(mi for mi, _, _ in items)
    rC = sum(mi * np.array(p) for mi, p, _ in items) / m
    I = np.zeros((3, 3))
    for mi, p, own in items:
        d = np.array(p) - rC
        I += mi * (d @ d * np.eye(3) - np.outer(d, d)) + (np.diag(own) if own is not None else 0.0)
    v = paper.vehicle
    assert m == pytest.approx(v["mass"], abs=1e-12)
    np.testing.assert_allclose(v["r_C"], rC, atol=5e-6)
    np.testing.assert_allclose(v["inertia"], I, atol=5e-6)
    # lower and aft (towards the hitch, +x) of the controller's estimate
    assert v["r_C"][2] < paper.controller["r_C"][2] and v["r_C"][0] > 0
    # the rope hangs from the hitch of the budget, on the edge facing the cart
    np.testing.assert_array_equal(paper.rope["attach_body"], [0.22, 0.0, -0.03])
    assert paper.cart["position"][0] > paper.rope["attach_body"][0]
    assert np.all(np.linalg.eigvalsh(frame_properties(v)[2]) > 0)


@pytest.mark.parametrize("law", LAWS)
def test_law_names_map_to_tr_params(paper, law):
    expected = {"crmrac": ("mrac", "independent"), "emod": ("emod", "independent"),
                "pd": ("none", "independent"), "locked": ("mrac", "locked")}[law]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", P.ParameterWarning)
        for params in (paper.controller_params(law), paper.with_law(law).controller_params()):
            assert (params["law"], params["alloc"]) == expected
            assert params["dt"] == 1.0 / 150.0
    flown = paper.with_law(law)
    assert flown.law == law and paper.law == "crmrac"              # with_law copies
    assert flown.controller["alloc"] == "independent"              # the file's own alloc is kept


def test_with_law_rejects_an_unknown_law(paper):
    with pytest.raises(S.ScenarioError, match="controller.law"):
        paper.with_law("lqr")


def test_controller_params_warns_about_the_papers_M(paper):
    with pytest.warns(P.ParameterWarning, match="'M'"):
        paper.controller_params()


def test_to_toml_dict_round_trips_and_is_json(paper):
    d = paper.to_toml_dict()
    json.dumps(d, allow_nan=False)
    assert d["controller"]["theta_bar"] == "zeros"
    again = S.from_dict(copy.deepcopy(d))
    assert again.to_toml_dict() == d
    flown = S.load(PAPER, ["rope.length=2.5", "controller.law=emod"])
    d2 = flown.to_toml_dict()
    assert d2["rope"]["length"] == 2.5 and d2["controller"]["law"] == "emod"


# ------------------------------------------------------------------ overrides

_WAYPOINTS = "[{t=0.0, r=[0,0,1], theta=0.0, psi=0.0}, {t=5.0, r=[1,0,1], theta=0.1, psi=0.2}]"


@pytest.mark.parametrize("text, get, expected", [
    ("cart.mass=7.5", lambda s: s.cart["mass"], 7.5),
    ("rope.length=2.0", lambda s: s.rope["length"], 2.0),
    ("rope.stiffness=5000", lambda s: s.rope["stiffness"], 5000.0),
    ("vehicle.mass=2.2", lambda s: s.vehicle["mass"], 2.2),
    ("vehicle.r_C=[0.01,0,0]", lambda s: s.vehicle["r_C"], [0.01, 0.0, 0.0]),
    ("vehicle.inertia={diag=[0.03,0.02,0.05]}", lambda s: s.vehicle["inertia"], np.diag([0.03, 0.02, 0.05])),
    ("vehicle.inertia=[[0.02,0,0.001],[0,0.04,0],[0.001,0,0.05]]", lambda s: s.vehicle["inertia"][0, 2], 0.001),
    ("sensors.mocap_rate_hz=100", lambda s: s.sensors["mocap_rate_hz"], 100.0),
    ("sensors.delay_s=0.03", lambda s: s.sensors["delay_s"], 0.03),
    ("controller.rate_hz=200", lambda s: (s.controller["rate_hz"], s.substeps), (200.0, 6)),
    ("controller.law=emod", lambda s: s.law, "emod"),
    ('controller.law="pd"', lambda s: s.law, "pd"),
    ("controller.KP={diag=[4,7,5.5,35,20,50]}", lambda s: s.controller["KP"][5, 5], 50.0),
    ("duration_s=10", lambda s: s.duration_s, 10.0),
    ("seed=7", lambda s: s.seed, 7),
    ('name="other"', lambda s: s.name, "other"),
    (f"reference.waypoints={_WAYPOINTS}", lambda s: (s.waypoints["t"].tolist(), s.waypoints["psi"].tolist()),
     ([0.0, 5.0], [0.0, 0.2])),
    ("plant.rate_hz=1500", lambda s: s.substeps, 10),
])
def test_override_lands(text, get, expected):
    s = S.load(PAPER, [text])
    got = get(s)
    if isinstance(expected, np.ndarray) or isinstance(got, np.ndarray):
        np.testing.assert_array_equal(got, expected)
    else:
        assert got == expected
    assert s.overrides == (text,)


def test_overrides_apply_in_order_and_together():
    s = S.load(PAPER, ["rope.length=2.0", "rope.length=2.5", "plant.rate_hz=1000", "controller.rate_hz=100"])
    assert s.rope["length"] == 2.5 and s.substeps == 10
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", P.ParameterWarning)
        assert S.load(PAPER, ("controller.rate_hz=200",)).controller_params()["dt"] == 0.005


def test_override_of_the_reference_changes_reference():
    s = S.load(PAPER, [f"reference.waypoints={_WAYPOINTS}"])
    ref = s.reference(np.array([0.0, 2.5, 5.0, 9.0]))
    np.testing.assert_allclose(ref["r"][:, 0], [0.0, 0.5, 1.0, 1.0])
    np.testing.assert_allclose(ref["theta"], [0.0, 0.05, 0.1, 0.1])
    np.testing.assert_allclose(ref["psi_dot"][[0, 2, 3]], 0.0)
    assert ref["psi_dot"][1] == pytest.approx(1.875 * 0.2 / 5.0)     # peak speed of the quintic


@pytest.mark.parametrize("text, key, reason", [
    ("rope.length", None, "section.key=value"),
    ("rope.length.x=1", "rope.length.x", "one dot"),
    ("ropes.length=1", "ropes.length", "unknown key"),
    ("rope.lenght=1", "rope.lenght", "did you mean 'length'"),
    ("vehicle=1", "vehicle", "is a section"),
    ("durations=1", "durations", "unknown key"),
    ("rope.length=[1,", "rope.length", "not a TOML value"),
    ("rope.length=1 m", "rope.length", "not a TOML value"),
    ("controller.dt=0.01", "controller.dt", "unknown key"),
])
def test_bad_override_text_is_named(text, key, reason):
    with pytest.raises(S.ScenarioError) as info:
        S.load(PAPER, [text])
    assert info.value.key == key and reason in info.value.reason, str(info.value)
    assert info.value.source == f"--set {text}"


# ------------------------------------------------------------------ unknown and missing keys

@pytest.mark.parametrize("section, key", [
    ("", "durations_s"), ("", "law"), ("vehicle", "masss"), ("vehicle", "I"), ("motors", "tau"),
    ("servos", "rate_limit"), ("rope", "lenght"), ("cart", "inertia"), ("sensors", "delay"),
    ("plant", "rate"), ("initial", "r"), ("reference", "points"), ("controller", "dt"),
    ("controller", "Kp"), ("controller", "mass"),
])
def test_unknown_key_is_named_with_the_known_ones(raw, section, key):
    bad = copy.deepcopy(raw)
    (bad[section] if section else bad)[key] = 1.0
    with pytest.raises(S.ScenarioError) as info:
        S.from_dict(bad, path="x.toml")
    dotted = f"{section}.{key}" if section else key
    assert info.value.key == dotted and "unknown key" in info.value.reason
    known = S._known_keys(section)
    assert all(k in info.value.reason for k in known), info.value.reason
    assert str(info.value).startswith("x.toml: ")


def test_unknown_section_is_named(raw):
    bad = dict(raw, wind={"speed": 3.0})
    with pytest.raises(S.ScenarioError, match=r"'wind'.*\[vehicle\]"):
        S.from_dict(bad)


def _every_key():
    for section in S.SCHEMA:
        for key in S._known_keys(section):
            if key not in ("P",):
                yield section, key


@pytest.mark.parametrize("section, key", list(_every_key()))
def test_every_schema_key_is_required(raw, section, key):
    bad = copy.deepcopy(raw)
    del (bad[section] if section else bad)[key]
    dotted = f"{section}.{key}" if section else key
    with pytest.raises(S.ScenarioError) as info:
        S.from_dict(bad)
    assert info.value.key == dotted and "missing" in info.value.reason


@pytest.mark.parametrize("section", [s for s in S.SCHEMA if s])
def test_missing_section_is_named(raw, section):
    bad = {k: v for k, v in raw.items() if k != section}
    with pytest.raises(S.ScenarioError) as info:
        S.from_dict(bad)
    assert info.value.key == section and "missing section" in info.value.reason


def test_section_must_be_a_table(raw):
    with pytest.raises(S.ScenarioError, match="must be a table"):
        S.from_dict(dict(raw, rope=3.0))


def test_not_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = ")
    with pytest.raises(S.ScenarioError, match="not valid TOML"):
        S.load(bad)
    with pytest.raises(FileNotFoundError):
        S.load(tmp_path / "nope.toml")


# ------------------------------------------------------------------ bad values

_WP = "{{t={t}, r=[0,0,1], theta={th}, psi=0.0}}"


def _wps(*pairs):
    return "[" + ", ".join(_WP.format(t=t, th=th) for t, th in pairs) + "]"


BAD_VALUES = [
    ("duration_s=0", "duration_s", "> 0"),
    ("duration_s=nan", "duration_s", "finite"),
    ("duration_s=inf", "duration_s", "finite"),
    ('duration_s="30"', "duration_s", "number"),
    ("seed=-1", "seed", ">= 0"),
    ("seed=1.5", "seed", "integer"),
    ("seed=true", "seed", "integer"),
    ("name=3", "name", "string"),
    ('name=""', "name", "non-empty"),
    ("vehicle.mass=0", "vehicle.mass", "> 0"),
    ("vehicle.mass=-2", "vehicle.mass", "> 0"),
    ("vehicle.mass=true", "vehicle.mass", "number"),
    ("vehicle.mass=0.15", "vehicle.mass", "4 propeller_mass"),
    ("vehicle.r_C=[0,0]", "vehicle.r_C", "3 numbers"),
    ("vehicle.r_C=0.0", "vehicle.r_C", "array of numbers"),
    ("vehicle.r_C=[0,0,inf]", "vehicle.r_C", "finite"),
    ('vehicle.r_C=[0,"a",0]', "vehicle.r_C", "array of numbers"),
    ("vehicle.r_C=[0,true,0]", "vehicle.r_C", "array of numbers"),
    ("vehicle.inertia={diag=[0.02,0.04]}", "vehicle.inertia", "3 entries"),
    ("vehicle.inertia={offdiag=[0,0,0]}", "vehicle.inertia", "diag"),
    ("vehicle.inertia=[[0.02,0],[0,0.04]]", "vehicle.inertia", "3x3"),
    ("vehicle.inertia=[[0.02,0,0],[0,0.04],[0,0,0.05]]", "vehicle.inertia", "ragged"),
    ("vehicle.inertia={diag=[0.02,-0.04,0.05]}", "vehicle.inertia", "positive definite"),
    ("vehicle.inertia=[[0.02,0.001,0],[0,0.04,0],[0,0,0.05]]", "vehicle.inertia", "symmetric"),
    ("vehicle.inertia={diag=[0.01,0.01,0.05]}", "vehicle.inertia", "triangle"),
    ("vehicle.inertia={diag=[0.003,0.04,0.042]}", "vehicle.inertia", "spinning groups"),
    ("vehicle.inertia={diag=[0.02,0.04,nan]}", "vehicle.inertia", "finite"),
    ("vehicle.propeller_mass=0", "vehicle.propeller_mass", "> 0"),
    ("vehicle.propeller_inertia=[1e-6,1e-6,1e-4]", "vehicle.propeller_inertia", "triangle"),
    ("vehicle.propeller_inertia=[-1e-6,6e-5,6e-5]", "vehicle.propeller_inertia[0]", ">= 0"),
    ("vehicle.propeller_inertia=[1e-6,6e-5]", "vehicle.propeller_inertia", "3 numbers"),
    ("vehicle.Lx=0", "vehicle.Lx", "> 0"),
    ("vehicle.Ly=-0.15", "vehicle.Ly", "> 0"),
    ("vehicle.Lz=-0.01", "vehicle.Lz", ">= 0"),
    ("vehicle.k=0", "vehicle.k", "> 0"),
    ("vehicle.kT=-0.016", "vehicle.kT", "> 0"),
    ("motors.T_max=-1", "motors.T_max", "> 0"),
    ("motors.T_max=4", "motors.T_max", "weight"),
    ("motors.time_constant_s=0", "motors.time_constant_s", "> 0"),
    ("motors.time_constant_s=1e-4", "motors.time_constant_s", "too fast"),
    ('motors.pwm_map="linear"', "motors.pwm_map", "quadratic"),
    ("motors.pwm_map=1", "motors.pwm_map", "string"),
    ("motors.hover_fraction=1", "motors.hover_fraction", "< 1"),
    ("motors.hover_fraction=0", "motors.hover_fraction", "> 0"),
    ("servos.rate_limit_deg_s=0", "servos.rate_limit_deg_s", "> 0"),
    ("servos.bandwidth_hz=-8", "servos.bandwidth_hz", "> 0"),
    ("servos.bandwidth_hz=1000", "servos.bandwidth_hz", "cannot resolve"),
    ("servos.accuracy_deg=-1", "servos.accuracy_deg", ">= 0"),
    ("servos.resolution_deg=-0.29", "servos.resolution_deg", ">= 0"),
    ("servos.limit_deg=200", "servos.limit_deg", "<= 180"),
    ("servos.limit_deg=0", "servos.limit_deg", "> 0"),
    ("rope.length=0", "rope.length", "> 0"),
    ("rope.stiffness=-5", "rope.stiffness", "> 0"),
    ("rope.stiffness=1e8", "rope.stiffness", "too fast"),
    ("rope.damping=-1", "rope.damping", ">= 0"),
    ("rope.damping=1e5", "rope.damping", "too fast"),
    ("rope.attach_body=[0,0]", "rope.attach_body", "3 numbers"),
    ("cart.mass=0", "cart.mass", "> 0"),
    ("cart.position=[1,0,0]", "cart.position", "2 numbers"),
    ("cart.hitch_height=-0.1", "cart.hitch_height", ">= 0"),
    ("cart.rolling_resistance=1.5", "cart.rolling_resistance", "<= 1"),
    ("cart.rolling_resistance=-0.01", "cart.rolling_resistance", ">= 0"),
    ("sensors.mocap_rate_hz=0", "sensors.mocap_rate_hz", "> 0"),
    ("sensors.mocap_rate_hz=2400", "sensors.mocap_rate_hz", "plant.rate_hz"),
    ("sensors.position_noise_m=-1e-3", "sensors.position_noise_m", ">= 0"),
    ("sensors.delay_s=-0.01", "sensors.delay_s", ">= 0"),
    ("sensors.delay_s=inf", "sensors.delay_s", "finite"),
    ("sensors.attitude_noise_deg=-1", "sensors.attitude_noise_deg", ">= 0"),
    ("sensors.rate_noise_deg_s=-3", "sensors.rate_noise_deg_s", ">= 0"),
    ("plant.rate_hz=900", "plant.rate_hz", ">= 1000"),
    ("plant.rate_hz=1250", "plant.rate_hz", "integer multiple"),
    ("initial.q=[0,0,1,0,0]", "initial.q", "6 numbers"),
    ("initial.q=[0,0,1,0,1.2,0]", "initial.q", "theta_max"),
    ("initial.qdot=[0,0,0,0,0,nan]", "initial.qdot", "finite"),
    ("reference.waypoints=[]", "reference.waypoints", "at least 2"),
    (f"reference.waypoints={_wps((0.0, 0.0))}", "reference.waypoints", "at least 2"),
    ("reference.waypoints=3", "reference.waypoints", "at least 2"),
    (f"reference.waypoints={_wps((1.0, 0.0), (2.0, 0.0))}", "reference.waypoints[0].t", "t = 0"),
    (f"reference.waypoints={_wps((0.0, 0.0), (5.0, 0.0), (5.0, 0.0))}", "reference.waypoints[2].t",
     "strictly increasing"),
    (f"reference.waypoints={_wps((0.0, 0.0), (5.0, 0.0), (4.0, 0.0))}", "reference.waypoints[2].t",
     "strictly increasing"),
    (f"reference.waypoints={_wps((0.0, 0.0), (5.0, 1.2))}", "reference.waypoints[1].theta", "theta_max"),
    ("reference.waypoints=[{t=0.0, r=[0,0,1], theta=0.0}, {t=1.0, r=[0,0,1], theta=0.0, psi=0.0}]",
     "reference.waypoints[0]", "missing: ['psi']"),
    ("reference.waypoints=[{t=0.0, r=[0,0,1], theta=0.0, psi=0.0, yaw=1.0}, "
     "{t=1.0, r=[0,0,1], theta=0.0, psi=0.0}]", "reference.waypoints[0]", "unknown: ['yaw']"),
    ("reference.waypoints=[{t=0.0, r=[0,1], theta=0.0, psi=0.0}, {t=1.0, r=[0,0,1], theta=0.0, psi=0.0}]",
     "reference.waypoints[0].r", "3 numbers"),
    ("reference.waypoints=[0.0, 1.0]", "reference.waypoints[0]", "table"),
    ("controller.rate_hz=0", "controller.rate_hz", "> 0"),
    ("controller.rate_hz=160", "plant.rate_hz", "integer multiple"),
    ('controller.law="lqr"', "controller.law", "crmrac"),
    ('controller.law="mrac"', "controller.law", "crmrac"),
    ("controller.KP={diag=[1,1,1,1,1,-1]}", "controller.KP", "positive definite"),
    ("controller.KD={diag=[1,1,1]}", "controller.KD", "6 entries"),
    ("controller.gamma=[2.0]", "controller.gamma", "shape"),
    ('controller.alloc="magic"', "controller.alloc", "expected one of"),
    ('controller.adapt="some"', "controller.adapt", "expected one of"),
    ("controller.m=-2", "controller.m", "must be in [0.001, 100] kg"),
    ("controller.h_max=0", "controller.h_max", "must be in [1e-09, 1e+09]"),
    ("controller.p=1.5", "controller.p", "natural number"),
    ("controller.theta0=[[1.0]]", "controller.theta0", "shape"),
    ("controller.P={diag=[1,1,1,1,1,1,1,1,1,1,1,1]}", "controller.P", "(40)"),
]


@pytest.mark.parametrize("text, key, reason", BAD_VALUES, ids=[b[0][:60] for b in BAD_VALUES])
def test_bad_value_is_named_with_its_reason(text, key, reason):
    err = reject([text], key, reason)
    assert err.source in (f"{PAPER} (--set {text})", str(PAPER)), err.source


def test_a_bad_value_names_its_override():
    err = reject(["rope.length=0"], "rope.length", "> 0")
    assert str(err).startswith(f"{PAPER} (--set rope.length=0): 'rope.length': ")
    err = reject([f"reference.waypoints={_wps((0.0, 0.0), (5.0, 1.2))}"], "reference.waypoints[1].theta", "")
    assert "--set reference.waypoints=" in err.source


def test_bad_values_cover_every_section():
    sections = {b[1].split(".")[0] if "." in b[1] else "" for b in BAD_VALUES}
    assert sections >= {s for s in S.SCHEMA}


def test_a_flat_plate_inertia_is_accepted():
    """The triangle inequality holds with equality for a flat plate (docs' example inertia)."""
    s = S.load(PAPER, ["vehicle.inertia={diag=[0.03,0.02,0.05]}"])
    assert s.vehicle["inertia"][2, 2] == 0.05
