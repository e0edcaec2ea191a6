"""
Forged fixes over real DDS: neither a second UDP sender nor a second publisher moves it.

The loop of forged_dds.py: usbl_driver (UDP, PSIMSSB) and docking_controller (lockstep)
on one DDS domain, the plant and the device played here, 20 s of sim time from 46.5 m
through the switch to stage 2 (about 14 s). Compared with the run without an attacker:
the stage of every step, the switch time and every command, to the bit.
"""

import forged_dds
import pytest

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def clean(tmp_path_factory):
    """Return the run without an attacker."""
    return forged_dds.run(tmp_path_factory.mktemp('clean'))


def test_a_second_udp_sender_flooding_the_driver_changes_nothing(clean, tmp_path):
    """
    Check a process flooding the driver's port with fixes 5 m from the dock: no effect.

    device_host is the device's socket (host:port): the driver drops every forged
    datagram (counted as rejected.foreign_source); the controller's stages, switch time
    and commands are those of the run without the flood, and none of its fixes was
    implausible (none reached it). Broken on purpose once: device_host any: the driver
    published the forged fixes and the run differed (see the next tests for what the
    gate does with them).
    """
    assert clean['t_switch'] is not None and 10.0 < clean['t_switch'] < 18.0, clean['t_switch']
    assert not any(k.endswith('_implausible') for k in clean['counts']), clean['counts']
    flooded = forged_dds.run(tmp_path, flood_seconds=600.0)
    assert flooded['forged_sent'] > 1000 and flooded['foreign'] > 100, flooded
    assert flooded['stages'] == clean['stages']
    assert flooded['t_switch'] == clean['t_switch']
    assert flooded['taus'] == clean['taus']
    assert not any(k.endswith('_implausible') for k in flooded['counts'])


def test_a_forged_fix_on_the_fix_topic_is_rejected_by_the_gate(clean, tmp_path):
    """
    Check a second publisher on usbl/left and usbl/right: the plausibility gate holds.

    After every step's true fixes (from the driver) it publishes a pair that puts the
    dock 5 m ahead, stamped as the true ones: the path device_host cannot close. Each
    forged fix jumps 20-40 m from its transponder's fix of the same stamp: rejected as
    implausible, counted; stages, switch time and commands are those of the clean run.
    """
    forged = forged_dds.run(tmp_path, forge=True)
    n = len(clean['taus'])  # every step
    assert forged['counts'].get('left_implausible') == n, forged['counts']
    assert forged['counts'].get('right_implausible') == n
    assert forged['stages'] == clean['stages']
    assert forged['t_switch'] == clean['t_switch']
    assert forged['taus'] == clean['taus']


def test_without_the_gate_the_forged_pair_moves_the_controller(clean, tmp_path):
    """
    Check the attack is real: safety.plausibility false, the same pairs switch stage 2.

    So the comparison above can fail: without the gate the controller believes the
    forged 5 m, switches at once (at 46.5 m) and commands the clipped stage-2 wrench
    (-500, -100, 12.5).
    """
    moved = forged_dds.run(tmp_path, ['safety.plausibility=false'], t_max=2.0, forge=True)
    n = len(moved['taus'])
    assert moved['t_switch'] == 0.0 and moved['stages'][0] == 'stage2', moved['stages'][:3]
    assert moved['taus'][0][:2] == (-500.0, -100.0), moved['taus'][0]
    assert moved['taus'] != clean['taus'][:n]
