"""What second-order foreshortening costs, and what stiffening is worth, against a geometrically
exact two-link arm of our own (exact_two_link: the same modes, every order of the kinematics).

Measured (tip errors relative to each tip's peak deflection over the run):

- straight start, both joints driven (link 1 bends 5.4 % of its length, link 2 0.63 %):
  link 1 1.05e-3, link 2 1.06e-2 (its error is link 1's, carried to its small deflection);
  half the torques (2.7 %): 2.6e-4 and 2.7e-3. The error grows as the square of the
  deflection, as a third-order truncation does: below 1 % of link 2's peak up to about 5 %
  of link 1's length on this manoeuvre, below 1 % of link 1's up to about 17 %.
- elbow at 90 degrees, shoulder driven (link 1 bends 6.4 %): with stiffening 1.5e-3 and
  4.3e-3; without it link 1 is 2.1 % off and link 2 192 % (link 1's foreshortening, along
  link 2's normal at this elbow angle, drives link 2, which the linear model misses).
"""

import numpy as np
import pytest

from flexarm_env.model.arms import TwoLinkParameters
from flexarm_env.model.chain import chain_arm, chain_readouts
from flexarm_env.simulation import simulate

from .exact_two_link import ExactTwoLinkModel

pytestmark = [pytest.mark.slow, pytest.mark.filterwarnings("ignore::flexarm_env.errors.ModeBasisWarning")]

DT, EVERY = 2.5e-4, 40  # the multibody step and the comparison period (10 ms)


def _sine(shoulder, elbow, period=1.5):
    def torques(t):
        s = np.sin(2 * np.pi * t / period) if t < period else 0.0
        return np.array([shoulder * s, elbow * s])
    return torques


def _exact_tips(torques, elbow_deg=0.0, t_final=2.0):
    """The exact arm's tip deflections every 10 ms, (N, 2) [m]."""
    exact = ExactTwoLinkModel(TwoLinkParameters())
    t = np.arange(0.0, t_final + DT / 2, DT * EVERY)
    x0 = np.zeros(2 * exact.n)
    x0[1] = np.radians(elbow_deg)
    return np.array([exact.tip_deflections(x[:exact.n]) for x in exact.simulate(torques, t, x0=x0)])


def _tip_errors(torques, reference, elbow_deg=0.0, stiffening=True, t_final=2.0):
    """(relative tip errors of the multibody arm against the exact one, exact peaks / lengths)."""
    params = TwoLinkParameters(geometric_stiffening=stiffening)
    system = chain_arm(params)
    readouts = {k: f for k, f in chain_readouts(system).items() if k.endswith("tip_deflection")}
    q0 = np.zeros(system.n_coordinates)
    q0[system.coordinate_index("link2.theta")] = np.radians(elbow_deg)
    q0[system.coordinate_index("link2.R_x")] = params.link1_length
    initial = dict(zip(("q", "qd"), system.assemble(q0, np.zeros_like(q0), ["link1.theta", "link2.theta"]),
                       strict=True))
    result = simulate(torques, t_final, system=system, dt=DT, interpolation="linear", readouts=readouts,
                      initial_state=initial)
    ours = np.c_[result.readouts["link1_tip_deflection"][::EVERY], result.readouts["link2_tip_deflection"][::EVERY]]
    peaks = np.abs(reference).max(axis=0)
    return np.abs(ours - reference).max(axis=0) / peaks, peaks / [params.link1_length, params.link2_length]


def test_second_order_foreshortening_costs_the_square_of_the_deflection():
    full, deflection = _tip_errors(_sine(0.2, 0.05), _exact_tips(_sine(0.2, 0.05)))
    half, _ = _tip_errors(_sine(0.1, 0.025), _exact_tips(_sine(0.1, 0.025)))
    assert deflection[0] > 0.05  # link 1 bends several percent of its length (5.4 %)
    assert full[0] < 1.5e-3 and full[1] < 1.2e-2  # measured 1.05e-3, 1.06e-2
    assert half[0] < 4e-4 and half[1] < 4e-3  # 2.6e-4, 2.7e-3
    assert np.all(full / half > 3.5)  # third-order truncation: the relative error goes as deflection^2


def test_with_the_elbow_at_90_degrees_stiffening_is_what_gets_link_2_right():
    reference = _exact_tips(_sine(0.3, 0.0), elbow_deg=90.0)
    on, deflection = _tip_errors(_sine(0.3, 0.0), reference, elbow_deg=90.0)
    off, _ = _tip_errors(_sine(0.3, 0.0), reference, elbow_deg=90.0, stiffening=False)
    assert deflection[0] > 0.06
    assert on[0] < 2.5e-3 and on[1] < 6e-3  # measured 1.5e-3, 4.3e-3
    assert off[0] > 1e-2 and off[1] > 1.0  # 2.1e-2, and link 2 wrong by more than its own peak (1.9)
