"""Fig. 10's second panel: V (39) and ||dTheta||_{F,Gamma^-1} on a scale where they can be seen.

At the paper's h_max = 185.5, V stays near 4e-3 and ||dTheta|| below 0.7 while h sits at 183-185:
drawn on h's axis they are indistinguishable from zero. The lower panel is logarithmic.
"""
import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from tiltmrac.runtime import params, report
from tiltmrac.runtime.mission.scenario import load
from tiltmrac.runtime.sim.flight import fly

PAPER = Path(__file__).resolve().parents[1] / "scenarios" / "paper_cart.toml"


@pytest.fixture(scope="module")
def runs():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", params.ParameterWarning)
        sc = load(PAPER, ["duration_s=12.0"])          # past the rope's jerk at 10.1 s
    return [report.Run(Path("."), fly(sc, law), {}) for law in ("crmrac", "emod")]


def test_fig10_has_a_log_panel_of_v_and_dtheta(runs):
    fig = report.fig10_h(runs)
    top, low = fig.axes[0], fig.axes[1]
    assert low.get_yscale() == "log"
    lines = [ln for ln in low.get_lines() if len(ln.get_ydata()) > 2]   # not the taut-time marks
    assert len(lines) == 2 * len(runs)                     # V and ||dTheta|| per law
    for run in runs:
        v, d = run.col("V"), run.col("dtheta_norm")
        assert 1e-4 < np.nanmax(v) < 1e-2                  # what the panel must make visible
        drawn = [np.asarray(ln.get_ydata(), float) for ln in lines]
        for want in (v, d):                                # zeros are gaps on the log axis
            assert any(np.allclose(y, np.where(want > 0, want, np.nan), equal_nan=True) for y in drawn)
    lo, hi = low.get_ylim()
    assert lo < 1e-3 and hi > 0.5                          # both ranges inside the axis
    # on the h panel the same V would span under 1e-4 of the axis: why the panel exists
    h_lo, h_hi = top.get_ylim()
    assert np.nanmax(runs[0].col("V")) / (h_hi - h_lo) < 1e-3
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(label.startswith("V (39)") for label in labels) and any("ΔΘ" in label for label in labels)


def test_v_outside_the_barrier_is_a_gap_on_the_log_axis(runs):
    """V is logged as 0 where h <= 0 (docs/controller.md): not drawn (log(0)), not clipped."""
    run = runs[0]
    cols = dict(run.log.columns)
    cols["V"] = cols["V"].copy()
    cols["V"][:10] = 0.0
    log = dataclasses.replace(run.log, columns=cols)
    fig = report.fig10_h([report.Run(Path("."), log, {})])
    v_line = fig.axes[1].get_lines()[0]
    assert np.all(np.isnan(np.asarray(v_line.get_ydata(), float)[:10]))
