"""Theorem 5.1's premise on M (decision D-29), the theorem-consistent scenario, and the barrier's
behaviour near the constraint set (D-30, D-33); docs/barrier-study.md has the study."""
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

from tiltmrac import kernels
from tiltmrac.runtime import params
from tiltmrac.runtime.core.metrics import metrics
from tiltmrac.runtime.mission.scenario import EXTENDS, ScenarioError, load
from tiltmrac.runtime.sim.flight import fly

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "paper.toml"
PAPER = ROOT / "scenarios" / "paper_cart.toml"
THEOREM = ROOT / "scenarios" / "paper_cart_theorem.toml"


def raw_config(**change):
    with open(CONFIG, "rb") as f:
        return dict(tomllib.load(f), **change)


def quiet(fn, *args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", params.ParameterWarning)
        return fn(*args, **kw)


# ----------------------------------------------------------------------------- M = "P"

def test_m_from_p_is_the_solution_of_40_and_meets_the_premise():
    with warnings.catch_warnings():
        warnings.simplefilter("error", params.ParameterWarning)     # no warning: the premise holds
        par = params.validate(raw_config(M="P"))
    assert np.array_equal(par["M"], par["P"])
    A = params.reference_matrix(par["KP"], par["KD"])
    assert np.allclose(A.T @ par["M"] + par["M"] @ A, -par["Q1"], atol=1e-9)   # (40)
    assert params.lyapunov_margin(par["KP"], par["KD"], par["M"]) == pytest.approx(-1.0, abs=1e-9)
    assert params.premise_report(par).startswith("M meets")


def test_the_papers_m_violates_the_premise_by_49_84():
    with pytest.warns(params.ParameterWarning, match=r"largest eigenvalue 49\.84"):
        par = params.validate(raw_config())
    assert params.lyapunov_margin(par["KP"], par["KD"], par["M"]) == pytest.approx(49.8415, abs=1e-3)
    assert "violates" in params.premise_report(par) and "49.84" in params.premise_report(par)


def test_another_word_for_m_is_refused_by_name():
    with pytest.raises(params.ParameterError, match=r"'M': must be an array of shape \(12, 12\) or \"P\""):
        params.validate(raw_config(M="p"))


# ----------------------------------------------------------------------------- the scenario

def flat(table):
    """{(section, key): value} of a TOML-shaped dict; top-level keys as (key, None)."""
    return {(s, k): v for s, t in table.items() for k, v in (t.items() if isinstance(t, dict) else [(None, t)])}


def test_theorem_scenario_differs_from_the_paper_only_in_m():
    """D-29: the same flight as paper_cart.toml but M = P; nothing else (the name aside)."""
    paper, theorem = flat(quiet(load, PAPER).to_toml_dict()), flat(quiet(load, THEOREM).to_toml_dict())
    assert paper.keys() == theorem.keys()
    assert {key for key in paper if paper[key] != theorem[key]} == {("name", None), ("controller", "M")}
    with open(THEOREM, "rb") as f:
        own = tomllib.load(f)
    assert own == {EXTENDS: "paper_cart.toml", "name": "paper_cart_theorem", "controller": {"M": "P"}}
    sc = quiet(load, THEOREM)
    assert sc.premise_report().startswith("M meets")
    assert quiet(load, PAPER).premise_report().startswith("M violates")


def test_extends_names_a_missing_or_chained_base(tmp_path):
    (tmp_path / "a.toml").write_text(f'{EXTENDS} = "nowhere.toml"\nname = "a"\n')
    with pytest.raises(ScenarioError, match="'extends': cannot read"):
        load(tmp_path / "a.toml")
    (tmp_path / "b.toml").write_text(f'{EXTENDS} = "a.toml"\nname = "b"\n')
    with pytest.raises(ScenarioError, match="only one level"):
        load(tmp_path / "b.toml")
    (tmp_path / "c.toml").write_text(f'{EXTENDS} = 3\n')
    with pytest.raises(ScenarioError, match="'extends': must be a scenario file name"):
        load(tmp_path / "c.toml")


def test_a_variant_overrides_key_by_key(tmp_path):
    (tmp_path / "v.toml").write_text(f'{EXTENDS} = "{PAPER}"\nname = "v"\n[cart]\nmass = 7.0\n')
    sc = quiet(load, tmp_path / "v.toml")
    assert sc.cart["mass"] == 7.0 and sc.cart["rolling_resistance"] == 0.03   # the rest of [cart] kept
    assert quiet(load, tmp_path / "v.toml", ["cart.mass=5.0"]).cart["mass"] == 5.0   # --set still wins


# ----------------------------------------------------------------------------- the law with M = P

@pytest.mark.parametrize("seed", range(5))
def test_with_m_equal_p_the_barrier_leaves_the_adaptation_rate_unchanged(seed):
    """D-30: eta = e^T (P + V M) B = (1 + V) e^T P B when M = P, so (46) with sigma = 0 is (47) with
    sigma = 0, step for step, whatever h_max: the barrier acts only through sigma / (1 + V)."""
    rng = np.random.default_rng(seed)
    par = quiet(params.validate, raw_config(M="P"))
    e = rng.normal(0, 0.2, 12)
    phi = rng.normal(0, 1.0, 39)
    theta = rng.normal(0, 0.05, (39, 6))
    for h_max in (185.5, 3.0):
        nxt46, h_min = kernels.mrac_rk4_structured(theta, e, phi, np.zeros((39, 6)), par["P"], par["M"],
                                                   par["gamma"], h_max, 0.0, 1.0, par["dt"])
        nxt47 = kernels.emod_rk4_structured(theta, e, phi, par["P"], par["gamma"], 0.0, par["dt"])
        assert h_min > 0
        assert np.allclose(nxt46, nxt47, rtol=0, atol=1e-12)
    # with the paper's M = 1_12 the same point adapts faster under (46) than under (47)
    paper = quiet(params.validate, raw_config())
    nxt46, _ = kernels.mrac_rk4_structured(theta, e, phi, np.zeros((39, 6)), paper["P"], paper["M"],
                                           paper["gamma"], 3.0, 0.0, 1.0, paper["dt"])
    nxt47 = kernels.emod_rk4_structured(theta, e, phi, paper["P"], paper["gamma"], 0.0, paper["dt"])
    assert np.linalg.norm(nxt46 - theta) != pytest.approx(np.linalg.norm(nxt47 - theta), rel=1e-3)


# ----------------------------------------------------------------------------- flights near the barrier

def flown(path, law, *sets):
    sc = quiet(load, path, list(sets))
    log = fly(sc, law)
    return log, metrics(log, sc.motors["T_max"])


def test_at_h_max_3_the_papers_m_loses_the_barrier_and_m_p_keeps_it():
    """D-30, finding 2 and 3 of the barrier issue: at h_max = 3 with M = 1_12 (46) leaves C at the
    rope's jerk (10.3 s) and crashes while (47) flies the mission inside C; with M = P both stay
    inside (h_min about 2.2)."""
    log46, m46 = flown(PAPER, "crmrac", "controller.h_max=3.0")
    log47, m47 = flown(PAPER, "emod", "controller.h_max=3.0")
    assert not log46.completed and 10.0 < m46["h_first_violation_s"] < 11.0
    assert log47.completed and m47["h_first_violation_s"] is None and m47["h_min"] > 0
    for law in ("crmrac", "emod"):
        log, m = flown(THEOREM, law, "controller.h_max=3.0")
        assert log.completed and m["h_first_violation_s"] is None and 1.5 < m["h_min"] < 3.0


def test_the_papers_m_at_1000_hz_still_leaves_the_set():
    """D-30: sampling is not the mechanism. At 1000 Hz (plant 3 kHz) (46) with M = 1_12 leaves C at
    h_max = 3 as at 150 Hz."""
    log, m = flown(PAPER, "crmrac", "controller.h_max=3.0", "controller.rate_hz=1000.0", "plant.rate_hz=3000.0")
    assert m["h_first_violation_s"] is not None and not log.completed


# ----------------------------------------------------------------------------- D-19, measured

def test_translational_adaptation_carries_a_small_share_of_the_pull():
    """D-33: under adapt = "blocks" w's x, y, z come from Theta_tran alone, whose regressor
    Phi_tran = -m vec(R omega^x omega^x) is small near hover. Replayed from the (47) flight: while
    the rope is taut w_x is about a sixth of the cart's pull over m, w_y and w_z a few per cent of
    their PD feedback, while the rotational adaptation (pitch) exceeds its feedback."""
    from tiltmrac.runtime.campaign.barrier_study import w_share

    s = w_share(PAPER)
    assert s["replay_err"] < 0.1 * s["dtheta_logged_max"]        # the replay is the flight's law
    ax = s["axes"]
    assert 0.05 < ax["x"]["w_rms_taut"] / s["pull_rms"] < 0.35
    assert ax["y"]["ratio"] < 0.05 and ax["z"]["ratio"] < 0.1
    assert ax["pitch"]["ratio"] > 1.0


def test_a_study_cell_flies_into_a_fresh_directory_and_a_rerun_resumes(tmp_path, monkeypatch):
    """``make barrier-study`` from a fresh clone: a cell's campaign directory is created, checked
    and flown (it was refused, "exists and holds no campaign", because parts/ was made before the
    check); a rerun flies nothing; a directory holding something else is still refused."""
    from dask.distributed import Client

    from tiltmrac.runtime.campaign import barrier_study as B
    from tiltmrac.runtime.campaign.driver import CampaignError, finished_runs

    monkeypatch.chdir(ROOT)
    cell = (B.cell_dir(tmp_path, "1_12", 185.5), B.SCENARIOS["1_12"], ["duration_s=1.0"], ["pd"])
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
        B.fly_cells([cell], 1, client)
        assert finished_runs(cell[0]) == {0} and (cell[0] / "campaign.json").exists()
        B.fly_cells([cell], 1, client)                      # resumes: nothing left to fly
        foreign = tmp_path / "foreign"
        (foreign / "a_run").mkdir(parents=True)
        with pytest.raises(CampaignError, match="holds no campaign"):
            B.fly_cells([(foreign,) + cell[1:]], 1, client)
