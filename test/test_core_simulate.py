"""Closed-loop runs of Section 4: convergence in dt, docking, Sec. 2.3 suite, ZOH mode."""

import math

from auv_docking.core.laws.supervisor import Stage
from auv_docking.core.params import Scenario
from auv_docking.core.sim.simulate import EVENT_TOL, simulate
import pytest

PAPER = Scenario().with_values({'stage1.V_d': 1.6438})  # config/paper.yaml
NOISY = {'noise.enabled': True, 'actuation.filter_cutoff': 1.0}  # Sec. 4, second run
T_SWITCH_PAPER = 62.37  # [s] Sec. 4, printed to 10 ms


@pytest.fixture(scope='module')
def paper_run():
    """Return the continuous-mode run of the paper's scenario (dt = 0.01 s)."""
    return simulate(PAPER)


def true_range(res, row=-1):
    """Return the true distance [m] from the vehicle to the dock at a logged row."""
    return math.hypot(res.col('x')[row], res.col('y')[row])


def test_switch_time_converged_in_dt(paper_run):
    """Check halving dt moves the switch and stop times by under 1 ms."""
    fine = simulate(PAPER.with_values({'sim.dt': 0.005}))
    assert fine.t_switch == pytest.approx(paper_run.t_switch, abs=1e-3)
    assert fine.t_dock == pytest.approx(paper_run.t_dock, abs=1e-3)


def test_paper_scenario_switches_as_published_and_docks(paper_run):
    """Check the paper's run switches at t = 62.37 s (to the printed digits) and docks."""
    res = paper_run
    assert res.t_switch == pytest.approx(T_SWITCH_PAPER, abs=0.005)
    assert res.docked and res.final_stage == Stage.DOCKED
    assert res.t_switch < res.t_dock < PAPER.sim.t_max
    assert true_range(res) == pytest.approx(PAPER.supervisor.dock_range, abs=1e-4)
    stage = res.col('stage')
    assert set(stage[:-1]) == {1.0, 2.0} and (stage[1:] >= stage[:-1]).all()  # one-shot
    # Sec. 4 / PAPER_NOTES: the vehicle enters the 25 m circle beside the dock
    k = int((stage == 2.0).argmax())
    assert true_range(res, k) == pytest.approx(PAPER.supervisor.switch_range, abs=1e-3)
    assert abs(res.col('l_y')[k]) > 20.0


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_noisy_scenario_docks(seed):
    """Check the noisy scenario (Sec. 4, 1 rad/s actuation filter) docks for a seed."""
    res = simulate(PAPER.with_values({**NOISY, 'noise.seed': seed}))
    assert res.docked
    assert res.t_switch is not None and res.t_switch < res.t_dock < PAPER.sim.t_max
    # the stop is decided on the measured range; the true one is off by the fix noise
    # (std ~0.7 m per axis at the mid-point): 2.5 m is over 3 sigma of it
    assert true_range(res) < PAPER.supervisor.dock_range + 2.5


def test_transponder_and_direction_suite_runs_identically(paper_run):
    """Check the Sec. 2.3 suite gives the two-transponder run's switch and stop times."""
    res = simulate(PAPER.with_values({'station.suite': 'transponder_and_direction'}))
    assert res.docked
    assert res.t_switch == pytest.approx(paper_run.t_switch, abs=EVENT_TOL)
    assert res.t_dock == pytest.approx(paper_run.t_dock, abs=EVENT_TOL)


def test_zoh_controller_switches_within_one_period_and_docks(paper_run):
    """Check the 100 Hz zero-order-hold controller switches within 0.01 s and docks."""
    s = PAPER.with_values({'sim.control_rate_hz': 100.0, 'sim.continuous': False})
    res = simulate(s)
    assert res.docked and res.t_switch != paper_run.t_switch  # held: not the continuous run
    assert abs(res.t_switch - paper_run.t_switch) <= 1.0 / s.sim.control_rate_hz
    assert true_range(res) < PAPER.supervisor.dock_range + 0.01
