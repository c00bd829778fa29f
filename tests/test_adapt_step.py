"""A rejected sample must not move Theta_hat (issue 10, item 9; docs/controller.md, "What one
step may do to Theta_hat").

One step with Reference(theta_dot=-1e10) drove max|Theta_hat| of e-mod (47) to 4.7e13, and (47)
then failed on almost every later step. Now a step whose update would move Theta_hat by more
than 2 sqrt(h_max), the diameter of the set (37), in the Gamma^-1 norm is refused
(ERR_ADAPT_STEP, the last good command held, nothing advanced), under both laws, and the
controller goes on as if it had never seen the sample.
"""
import math

import numpy as np
import pytest
from controller_fixtures import paper_params, spin_rates

import tiltmrac
from tiltmrac import kernels

DT = 1 / 150
ADAPT = kernels.STATUS_ERR_ADAPT_STEP
N_AFTER = 2000


def sample(i):
    """A plausible sample i: hover at 1 m with a slow 5 cm / 3 deg wobble, its reference fixed."""
    t = i * DT
    q = np.array([0.05 * math.sin(0.7 * t), 0.04 * math.cos(0.5 * t), 1.0 + 0.03 * math.sin(0.9 * t),
                  math.radians(3) * math.sin(1.1 * t), math.radians(2) * math.sin(0.8 * t), 0.1])
    qdot = np.array([0.035 * math.cos(0.7 * t), -0.02 * math.sin(0.5 * t), 0.027 * math.cos(0.9 * t),
                     math.radians(3.3) * math.cos(1.1 * t), math.radians(1.6) * math.cos(0.8 * t), 0.0])
    meas = tiltmrac.Measurement(q=q, qdot=qdot, alpha=np.zeros(4), alpha_dot=np.zeros(4), Omega=np.zeros(4),
                                Omega_dot=spin_rates(np.full(4, 4.905)))
    ref = tiltmrac.Reference(r=[0.0, 0.0, 1.0], r_dot=np.zeros(3), r_ddot=np.zeros(3), psi=0.1)
    return t, meas, ref


def absurd(ref):
    """The issue's sample: a finite but absurd pitch-rate reference."""
    ref.theta_dot = -1e10
    return ref


@pytest.mark.parametrize("law", ["emod", "mrac"])
def test_an_absurd_reference_leaves_theta_hat_and_the_controller_recovers(law):
    ctrl, twin = tiltmrac.Controller(paper_params(law=law)), tiltmrac.Controller(paper_params(law=law))
    for i in range(300):
        t, meas, ref = sample(i)
        ctrl.step(t, meas, ref)
        twin.step(t, meas, ref)
    last_good = ctrl.step(*sample(300)).copy()
    twin.step(*sample(300))
    before = ctrl.theta_hat
    t, meas, ref = sample(301)
    cmd = ctrl.step(t, meas, absurd(ref))             # the twin never sees sample 301
    assert np.array_equal(ctrl.theta_hat, before), np.max(np.abs(ctrl.theta_hat))
    if law == "emod":
        # the step of (47) is refused: an error, the last good command held, nothing advanced
        assert cmd.status == ADAPT and cmd.flags() == ["ERR_ADAPT_STEP"] and not cmd.ok
        assert np.array_equal(cmd.T, last_good.T) and ctrl.steps == 301
    else:
        # (46) is outside its barrier at such an error and does not advance; never an adaptation
        assert cmd.status & (ADAPT | kernels.STATUS_OUTSIDE_BARRIER), cmd.flags()
    errors = 0
    for i in range(302, 302 + N_AFTER):
        t, meas, ref = sample(i)
        c = ctrl.step(t, meas, ref)
        w = twin.step(t, meas, ref)
        errors += not c.ok
        if law == "emod":   # the refused step changed nothing: the same commands as a twin's
            assert np.array_equal(c.T, w.T) and np.array_equal(c.alpha, w.alpha) and c.status == w.status, i
    assert errors == 0
    assert np.max(np.abs(ctrl.theta_hat)) < 10.0
    if law == "emod":
        assert np.array_equal(ctrl.theta_hat, twin.theta_hat)


@pytest.mark.parametrize("law", ["emod", "mrac"])
def test_sane_samples_never_meet_the_bound(law):
    """The bound leaves (46), (47) alone: 2000 plausible steps, none refused, Theta_hat moving,
    the largest step's weight (7.6e-7 measured) nine decades below the bound 4 h_max = 742."""
    ctrl = tiltmrac.Controller(paper_params(law=law))
    prev, widest = ctrl.theta_hat, 0.0
    for i in range(N_AFTER):
        assert not ctrl.step(*sample(i)).status & ADAPT, i
        widest, prev = max(widest, float(np.sum((ctrl.theta_hat - prev) ** 2 / 2.0))), ctrl.theta_hat
    assert np.any(ctrl.theta_hat != 0.0) and 0.0 < widest < 1e-5


def test_the_bound_is_the_diameter_of_the_constraint_set():
    """The same absurd sample with a larger h_max (a wider set (37)) is an adaptation, not refused:
    the bound is 2 sqrt(h_max) in the Gamma^-1 norm, not a fixed number."""
    refused = accepted = 0
    for h_max in (185.5, 1e9):
        ctrl = tiltmrac.Controller(paper_params(law="emod", h_max=h_max))
        ctrl.step(*sample(0))
        t, meas, ref = sample(1)
        ref.theta_dot = -1e4                # a step of weight 4.7e4: beyond 4 * 185.5, within 4e9
        cmd = ctrl.step(t, meas, ref)
        refused += bool(cmd.status & ADAPT)
        accepted += not (cmd.status & ADAPT)
        if not cmd.status & ADAPT:
            dtheta = ctrl.theta_hat
            assert np.sum(dtheta ** 2 / 2.0) <= 4 * h_max
    assert refused == 1 and accepted == 1
