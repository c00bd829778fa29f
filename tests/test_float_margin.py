"""The float build's margin: 10x below the cross-check's tolerance for the controller's kernels.

tests/test_cross_oracle.py passes the float build (tiltmrac.kernels_f32) at 1e-4 relative
against the oracle. The kernels the control step runs (the closure of firmware/replay.c,
firmware/sources.py: what the firmware links) must keep a tenfold margin below that, so
that a change which loses a digit in float shows here before it crosses the tolerance.
mrac_rk4, the flat RK4 of (46) that the structured step is checked against, is held to the
same margin.

Two do not have it yet (strict xfail: they fail here today, and the mark must go when they
reach the margin):
  * phi_ref: v~_2 = -sin(psi) v_1 + cos(psi) v_2 cancels (|v| ~ 30 N to ~0.02 N) before
    the atan; its absolute error, ~3e-8 rad, is float's resolution of that difference,
    and the oracle's floor of 1e-3 rad turns it into 2e-5 relative.
  * mrac_rk4: h_min = h_max - e^T M e - |dTheta|^2 of (38) near the barrier (h ~ 0.03 of
    h_max ~ 5.6) is a difference of numbers 200x larger than itself: 1.7e-6 absolute,
    6e-5 relative.
"""
from __future__ import annotations

import sys
import zlib
from pathlib import Path

import pytest
from crosscheck import worst_error
from sampling import KERNEL_NAMES

from tiltmrac import kernels_f32

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "firmware"))
import sources  # noqa: E402

TOLERANCE = 1e-4          # tests/test_cross_oracle.py, the float build
MARGIN = 10
N_POINTS = 1000
NOT_YET = {"phi_ref": "cancellation in v~_2 before the atan (module docstring)",
           "mrac_rk4": "h_min near the barrier is a difference of O(h_max) terms (module docstring)"}


def controller_kernels() -> list[str]:
    """The bound kernels the firmware's controller links (generated/tr_<name>.c in its closure;
    cpp/tr_allocation.c is bound as allocate and allocate_bounded), plus mrac_rk4."""
    files = sources.closure([ROOT / "firmware" / "replay.c"])
    names = {p.stem[3:] for p in files if p.parent.name == "generated"}
    if any(p.name == "tr_allocation.c" for p in files):
        names |= {"allocate", "allocate_bounded"}
    return sorted(n for n in names | {"mrac_rk4"} if n in KERNEL_NAMES)


def test_the_closure_holds_the_controllers_kernels():
    assert {"beta_given", "regressor", "control_input", "allocate"} <= set(controller_kernels())


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=NOT_YET[n]))
                                  if n in NOT_YET else n for n in controller_kernels()])
def test_float_build_within_a_tenth_of_its_tolerance(name):
    err, where = worst_error(kernels_f32, name, N_POINTS, seed=1 + zlib.crc32(name.encode()), float_inputs=True)
    assert err < TOLERANCE / MARGIN, f"{name}: float relative error {err:.3e} at {where}"
