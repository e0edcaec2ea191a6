"""The lockstep gate (ros/lockstep.py) without DDS: every step rule, in every order."""

from itertools import permutations
import random

from auv_docking.ros.lockstep import expected_fixes, listed_fixes, Lockstep, RESEND
import pytest

T1, T2, T3 = 10_000_000, 20_000_000, 30_000_000  # [ns] three control steps of 10 ms


def feed(gate: Lockstep, msg):
    """Hand one message ('twist', t) / ('left'|'right', t) / ('ready', t, listed) over."""
    kind, t_ns = msg[0], msg[1]
    if kind == 'twist':
        due = gate.on_twist(t_ns)
    elif kind == 'ready':
        due = gate.on_ready(t_ns, msg[2])
    else:
        due = gate.on_fix(kind, t_ns)
    if due not in (None, RESEND):
        gate.ran(due)
    return due


def test_marker_lists_the_fixes_to_wait_for():
    """
    Check the marker text round-trips and junk in it is ignored.

    Broken on purpose once (sides not filtered): the 'top=3' case failed.
    """
    assert listed_fixes([('left', 10), ('right', 15)]) == 'left=10;right=15'
    assert expected_fixes('left=10;right=15') == {'left': 10, 'right': 15}
    assert expected_fixes(listed_fixes([])) == {} and expected_fixes('base_link') == {}
    assert expected_fixes('right=7;top=3;left=x') == {'right': 7}


@pytest.mark.parametrize('order', list(permutations(range(4))))
def test_ideal_sensor_steps_once_in_any_order(order):
    """
    Check a step with both fixes stamped at it runs once, as soon as its inputs are in.

    The twist and both fixes of the step make it due whatever the order, with or without
    the marker; the marker that comes after the step is only recorded. Broken on purpose
    once (the twist rule removed): the orders with the marker last failed.
    """
    msgs = [('twist', T1), ('left', T1), ('right', T1), ('ready', T1, f'left={T1};right={T1}')]
    gate = Lockstep()
    got = [feed(gate, msgs[i]) for i in order]
    last_input = max(pos for pos, i in enumerate(order) if i != 3)
    assert got == [T1 if pos == last_input else None for pos in range(4)]
    assert gate.ready_ns == T1 and gate.last_ns == T1


def test_stale_fixes_do_not_complete_a_step():
    """
    Check the fixes of an earlier step do not make the next twist's step due.

    Broken on purpose once (min(fix_ns) >= twist_ns turned into >= 0): the twist of T2
    stepped on the fixes of T1.
    """
    gate = Lockstep()
    for msg in (('left', T1), ('right', T1), ('twist', T1)):
        feed(gate, msg)
    assert gate.last_ns == T1
    assert feed(gate, ('twist', T2)) is None
    assert feed(gate, ('left', T2)) is None
    assert feed(gate, ('right', T2)) == T2


def test_marker_waits_for_the_twist_and_the_fixes_it_lists():
    """
    Check a marker that comes first makes its step wait for every input it lists.

    A real USBL: at T2 only the left fix of a ping at T1 + 5 ms is sent (the right side
    has nothing new), so the step runs on that fix, not before. Broken on purpose once
    (inputs_in ignoring the listed fixes): the step ran on the twist.
    """
    gate = Lockstep()
    for msg in (('left', T1), ('right', T1), ('twist', T1)):
        feed(gate, msg)
    ping = T1 + 5_000_000
    assert feed(gate, ('ready', T2, f'left={ping}')) is None
    assert feed(gate, ('twist', T2)) is None  # the listed fix is not in yet
    assert feed(gate, ('left', ping)) == T2
    assert gate.pending_ns is None


@pytest.mark.parametrize('twist_first', [True, False])
def test_step_without_fixes_runs_on_its_marker(twist_first):
    """
    Check a step at which the USBL sent nothing runs on the marker and the twist.

    Broken on purpose once (the pending step ignored in due()): the step never ran.
    """
    gate = Lockstep()
    for msg in (('left', T1), ('right', T1), ('twist', T1)):
        feed(gate, msg)
    msgs = [('twist', T2), ('ready', T2, '')]
    got = [feed(gate, m) for m in (msgs if twist_first else msgs[::-1])]
    assert got == [None, T2]


def test_repeated_marker_resends_a_late_marker_is_recorded():
    """
    Check the marker of a step already run is recorded, and a repeat of it means RESEND.

    An older marker is ignored and does not move ready_ns back. Broken on purpose once
    (RESEND without ready_ns == last_ns): the first, late marker resent the command.
    """
    gate = Lockstep()
    for msg in (('left', T1), ('right', T1), ('twist', T1)):
        feed(gate, msg)
    assert feed(gate, ('ready', T1, f'left={T1};right={T1}')) is None  # late: recorded
    assert gate.ready_ns == T1
    assert feed(gate, ('ready', T1, f'left={T1};right={T1}')) == RESEND  # the step resent
    for msg in (('twist', T2), ('ready', T2, '')):
        feed(gate, msg)
    assert gate.last_ns == T2
    assert feed(gate, ('ready', T1, '')) is None and gate.ready_ns == T2
    assert feed(gate, ('ready', T2, '')) == RESEND


def test_a_step_not_run_is_not_resent():
    """
    Check a due step the node did not run (controller not active) is due again, not resent.

    Broken on purpose once (due() taking the step as run): the repeated marker was
    answered RESEND, for a command that was never sent.
    """
    gate = Lockstep()
    assert gate.on_ready(T1, '') is None and gate.on_twist(T1) == T1  # due, not run
    assert gate.on_ready(T1, '') == T1  # no step ran: due again, nothing to resend
    assert gate.on_twist(T2) is None and gate.on_ready(T2, '') == T2
    assert gate.latest_ns() == T2


def run_lockstep(rng: random.Random, steps: int):
    """
    Run a real-USBL lockstep simulation through the gate; return the steps run.

    The messages of each step come in a random order (one per writer). At each step
    each side has a fix with probability 0.3, stamped at a ping up to one step earlier;
    the marker lists what was sent. A step must run once, only after its twist and the
    fixes sent for it, and at the latest when its last message is in.
    """
    gate = Lockstep()
    ran = []
    for k in range(1, steps + 1):
        t = k * T1
        fixes = [(side, t - rng.choice((0, rng.randrange(T1)))) for side in ('left', 'right')
                 if rng.random() < 0.3]
        msgs = [('twist', t), *fixes, ('ready', t, listed_fixes(fixes))]
        rng.shuffle(msgs)  # one message per writer and step: any order is possible
        seen = set()
        for i, msg in enumerate(msgs):
            seen.add(msg[0])
            due = feed(gate, msg)
            if due is not None:
                assert due == t and {'twist', *(s for s, _ in fixes)} <= seen
                ran.append(due)
        assert ran and ran[-1] == t, f'step {k} did not run on all its messages'
    return ran


@pytest.mark.parametrize('seed', range(20))
def test_realistic_usbl_every_step_once_in_order(seed):
    """
    Check a random real-USBL run steps at every step, once, on complete inputs.

    Broken on purpose once (the marker's listed fixes ignored): the step ran before a
    listed fix came in.
    """
    assert run_lockstep(random.Random(seed), 200) == [k * T1 for k in range(1, 201)]


def test_horizon_is_the_step_being_computed():
    """
    Check horizon_ns: the step after the last one run, or the pending marker's if later.

    (The controller's stamp-ahead limit in lockstep.) Broken on purpose once: min for max
    failed the pending-marker case.
    """
    gate = Lockstep()
    assert gate.horizon_ns(T1) == T1 - 1  # nothing run yet: the step after 'step -1'
    feed(gate, ('twist', T1))
    for side in ('left', 'right'):
        feed(gate, (side, T1))
    assert gate.step_ns() == T1 and gate.horizon_ns(T1) == T2
    gate.on_ready(T3, 'left=30000000')  # a later step's marker, its inputs not in
    assert gate.pending_ns == T3 and gate.horizon_ns(T1) == T3
