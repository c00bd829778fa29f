"""Fly a scenario: the C flight simulation (cpp/sim/tr_sim.c) driven from a Scenario.

    fly(scenario, law) -> FlightLog          (docs/simulation.md)

This module only translates: the scenario's keys into the simulator's
``tr_sim_config`` (SI units, the true vehicle split into the frame and the four
spinning groups of the Kane model), the waypoints into one reference row per
control step, and the C log rows into named columns. The step loop, plant,
actuators, sensors and controller run in C; Python is entered once per simulated
second to report progress.

Nothing here imports sympy or casadi.
"""
from __future__ import annotations

import time
import warnings
from typing import Any, Callable

import numpy as np

from tiltmrac import kernels

from .. import params as _params
from ..core.geometry import frame_properties
from ..core.logio import FlightLog


def servo_offsets(servos: dict, seed: int) -> np.ndarray:
    """Fixed mounting offsets (4,) rad of the tilt servos, uniform in +-accuracy_deg (seeded)."""
    rng = np.random.default_rng([seed, 0x5E7])
    return np.radians(rng.uniform(-1.0, 1.0, 4) * servos["accuracy_deg"])


def sim_config(scenario: Any, g: float) -> dict:
    """The tr_sim_config dict (cpp/sim/tr_sim.h) of a scenario; g (m/s^2) from the controller."""
    v, mo, sv, ro, ca, se = (scenario.vehicle, scenario.motors, scenario.servos, scenario.rope,
                             scenario.cart, scenario.sensors)
    m_f, r_f, I_f = frame_properties(v)
    return dict(
        m_f=m_f, r_f=r_f, I_f=I_f.reshape(9), m_p=v["propeller_mass"], J=v["propeller_inertia"],
        Lx=v["Lx"], Ly=v["Ly"], Lz=v["Lz"], k=v["k"], kT=v["kT"], g=g,
        T_max=mo["T_max"], motor_tau=mo["time_constant_s"], pwm_quadratic=int(mo["pwm_map"] == "quadratic"),
        hover_fraction=mo["hover_fraction"],
        servo_rate_max=np.radians(sv["rate_limit_deg_s"]), servo_wn=2.0 * np.pi * sv["bandwidth_hz"],
        servo_offset=servo_offsets(sv, scenario.seed), servo_resolution=np.radians(sv["resolution_deg"]),
        servo_limit=np.radians(sv["limit_deg"]),
        rope_length=ro["length"], rope_k=ro["stiffness"], rope_c=ro["damping"], rope_attach=ro["attach_body"],
        cart_mass=ca["mass"], cart_p0=ca["position"], hitch_height=ca["hitch_height"],
        c_rr=ca["rolling_resistance"],
        mocap_period=1.0 / se["mocap_rate_hz"], pos_noise=se["position_noise_m"], delay=se["delay_s"],
        att_noise=np.radians(se["attitude_noise_deg"]), rate_noise=np.radians(se["rate_noise_deg_s"]),
        substeps=scenario.substeps, seed=scenario.seed,
        q0=scenario.initial["q"], qdot0=scenario.initial["qdot"],
    )


def reference_rows(scenario: Any, n_steps: int, dt: float) -> np.ndarray:
    """(n_steps, 15) reference of each control step t_k = k dt: r, r_dot, r_ddot, theta x3, psi x3."""
    t = dt * np.arange(n_steps)
    ref = scenario.reference(t)
    cols = [ref["r"], ref["r_dot"], ref["r_ddot"]]
    cols += [ref[k][:, None] for k in ("theta", "theta_dot", "theta_ddot", "psi", "psi_dot", "psi_ddot")]
    return np.ascontiguousarray(np.hstack(cols), dtype=float)


def columns_of(rows: np.ndarray) -> dict:
    """Named log columns (docs/simulation.md) of the (n, 65) C log; status as int32."""
    out = {name: rows[:, i].copy() for i, name in enumerate(kernels.Flight.COLUMNS)}
    out["status"] = out["status"].astype(np.int32)
    return out


def fly(scenario: Any, law: str | None = None, progress: Callable[[float, float], None] | None = None) -> FlightLog:
    """Fly ``scenario`` with ``law`` (crmrac | emod | pd | locked; default controller.law).

    progress(t_done, t_total) is called after every simulated second (s). Returns
    the FlightLog of every control step flown; ``completed`` is false and ``failure``
    names why when the vehicle crashed or diverged before duration_s.
    """
    law = scenario.law if law is None else law
    with warnings.catch_warnings():
        # the paper's M = 1_12 violates a premise of Theorem 5.1; the loader says so once, the run flies it
        warnings.simplefilter("ignore", _params.ParameterWarning)
        params = scenario.controller_params(law)
    dt = params["dt"]
    n_steps = int(round(scenario.duration_s / dt))
    flight = kernels.Flight(sim_config(scenario, params["g"]), params, reference_rows(scenario, n_steps, dt))
    chunk = max(1, int(round(1.0 / dt)))
    parts, done = [], 0
    t0 = time.perf_counter()
    while done < n_steps and flight.failure is None:
        rows = flight.run(min(chunk, n_steps - done))
        parts.append(rows)
        done += rows.shape[0]
        if progress is not None:
            progress(done * dt, n_steps * dt)
    wall = time.perf_counter() - t0
    log = np.vstack(parts) if parts else np.empty((0, len(kernels.Flight.COLUMNS)))
    meta = dict(T_max=float(scenario.motors["T_max"]), dt=dt, plant_rate_hz=float(scenario.plant["rate_hz"]),
                substeps=scenario.substeps, steps_planned=n_steps, seed=scenario.seed)
    return FlightLog(columns=columns_of(log), law=law, scenario=scenario.name,
                     completed=flight.failure is None and done == n_steps, failure=flight.failure,
                     wall_s=wall, meta=meta)
