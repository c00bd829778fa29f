"""D-12 against the configurations that fly (decision D-31).

`test_closed_loop.py::test_hover_trim_carries_the_uav_weight_only` checks beta with its own m = 2.0,
so it cannot notice a configuration that says m = 8.2 (the UAV and the cart). These tests read m
from configs/paper.toml and from every scenario's [controller], and hold it against the weight the
thrusts must carry: the true vehicle's (vehicle.mass), never the vehicle and the cart, whose weight
the ground carries.
"""
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import tiltmrac
from tiltmrac.runtime import params
from tiltmrac.runtime.mission.scenario import load
from tiltmrac.runtime.sim.flight import fly

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "paper.toml"
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))


def quiet(fn, *a, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", params.ParameterWarning)
        return fn(*a, **kw)


def hover_thrust(par) -> float:
    """Sum of the four thrusts (N) the control step commands at exact hover on its reference."""
    ctrl = tiltmrac.Controller(dict(par, law="none"))
    meas, ref = tiltmrac.Measurement(), tiltmrac.Reference()
    meas.q[:] = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    meas.Omega_dot[:] = math.sqrt(par["m"] * par["g"] / 4 / par["k"])
    ref.r[:] = [0.0, 0.0, 1.0]
    for k in range(3):                   # the second step already uses its own v_tran (D-9)
        cmd = ctrl.step(k * par["dt"], meas, ref)
    assert cmd.ok
    return float(np.sum(cmd.T))


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_the_configured_m_is_the_uav_alone(path):
    """Each scenario's controller m is its true vehicle's mass, and hover trims to that weight."""
    sc = quiet(load, path)
    par = quiet(sc.controller_params, "pd")
    assert par["m"] == pytest.approx(sc.vehicle["mass"], rel=1e-12), \
        f"{path.name}: controller.m = {par['m']} kg, the vehicle weighs {sc.vehicle['mass']} kg"
    assert par["m"] < sc.vehicle["mass"] + sc.cart["mass"]
    assert hover_thrust(par) == pytest.approx(sc.vehicle["mass"] * par["g"], rel=1e-9)


def test_the_flight_configuration_trims_to_the_papers_uav_weight():
    """configs/paper.toml (what `tiltmrac fly` flies, D-12): 2.0 kg, the UAV of Section VI."""
    par = quiet(params.load, CONFIG)
    assert hover_thrust(par) == pytest.approx(2.0 * 9.81, rel=1e-9)
    assert par["m"] == quiet(load, ROOT / "scenarios" / "paper_cart.toml").vehicle["mass"]


def test_the_plant_hovers_on_the_configured_weight():
    """Closed loop: over 2-5 s of slack-rope hover the realized thrusts carry the vehicle's weight and
    the configuration's m g alike, to 2 % (with m = 8.2 kg it stops at 0.6 s, attitude lost)."""
    sc = quiet(load, ROOT / "scenarios" / "paper_cart.toml", ["duration_s=5.0"])
    log = fly(sc, "pd")
    c = log.columns
    late = c["t"] >= 2.0
    total = (c["T_1"] + c["T_2"] + c["T_3"] + c["T_4"])[late]
    assert log.completed
    assert np.mean(total) == pytest.approx(sc.vehicle["mass"] * sc.controller["g"], rel=0.02)
    assert np.mean(total) == pytest.approx(sc.controller["m"] * sc.controller["g"], rel=0.02)
