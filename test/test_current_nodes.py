"""
Through the node graph: a cross-current docks in lockstep like the offline ZOH run.

The current is set in the plant simulator's parameter block only (the harness), so the
controller's scenario keeps current = 0 while the plant has one; the controller's
estimate on docking/current (frame `station`) converges on the truth. Broken on purpose
once: the node not publishing docking/current fails the topic check.
"""

from auv_docking.bags.reader import read_topics
from auv_docking.config import load_scenario
from auv_docking.core.models.ocean import current_at
from auv_docking.core.models.vehicle import rk4_plant
from auv_docking.core.sim.simulate import simulate
from auv_docking.harness import run_scenario
from auv_docking.nodes.plant_simulator import PlantSimulator
import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_util import next_domain_id, ros_graph

pytestmark = pytest.mark.ros


def test_cross_current_docks_through_the_nodes_like_offline(tmp_path):
    """Lockstep at 10 Hz, 0.15 m/s cross current: docked, times within 0.1 s of ZOH."""
    s = load_scenario('anywhere.yaml', ['sim.continuous=false', 'sim.control_rate_hz=10',
                                        'estimator.enabled=true',
                                        'current.speed=0.15', 'current.direction_deg=0'])
    ref = simulate(s).summary()
    bag = tmp_path / 'bag'
    summ = run_scenario(s, bag=bag, domain_id=next_domain_id())
    assert ref['docked'] and summ['docked'], summ
    assert summ['t_switch'] == pytest.approx(ref['t_switch'], abs=0.1)
    assert summ['t_dock'] == pytest.approx(ref['t_dock'], abs=0.1)
    data = read_topics(bag, topics=['docking/current', 'docking/errors'])
    cur = data['docking/current'].messages
    assert cur and all(m.header.frame_id == 'station' for m in cur)
    last = cur[-1].vector
    assert np.hypot(last.x - 0.15, last.y) < 0.01
    err = data['docking/errors'].messages[-1]
    names = list(err.name)
    assert err.position[names.index('current_x')] == pytest.approx(last.x, abs=1e-3)


@pytest.mark.parametrize('current', [{'current.speed': 0.15, 'current.direction_deg': 30.0},
                                     {'current.x': 0.1, 'current.rotation_rate': 12.0},
                                     {'current.speed': 0.2, 'current.strength_amplitude': 0.5}])
def test_plant_period_is_the_substeps_with_the_current_at_each(current):
    """
    Check the plant's period: RK4 substeps with current_at at each, to the bit.

    A steady current is read once (hoisted), a turning or tidal one at every substep.
    Broken on purpose once: the current always hoisted failed the turning and tidal cases.
    """
    with ros_graph(next_domain_id()) as (ctx, add):
        plant = add(PlantSimulator(context=ctx, parameter_overrides=[
            Parameter('lockstep', value=True), Parameter('sim.dt', value=0.002)]
            + [Parameter(k, value=v) for k, v in current.items()]))
        s = plant.scenario
        plant.k, plant.tau = 700, (120.0, -30.0, 8.0)  # at t = 7 s
        x = plant.x
        h = plant.period_ns * 1e-9 / plant.n_sub
        assert plant.n_sub > 1
        for i in range(plant.n_sub):
            x = rk4_plant(x, plant.tau, h, s, current_at(s.current, 7.0 + i * h))
        plant.advance()
        assert plant.x == x and plant.k == 701
