"""What the nodes log (ros/events.py), as pure functions: no DDS."""

from auv_docking.ros.events import (INFO, overrides_count, params_files, start_events,
                                    state_events, WARN)


def test_parameter_source_and_warning_without_a_file():
    """Check the start lines: the files and overrides, or a WARN for the built-in defaults."""
    args = ['--ros-args', '--params-file', 'a.yaml', '-p', 'x:=1', '--params-file', 'b.yaml']
    assert params_files(args, ['prog', '--ros-args', '--params-file', 'a.yaml']) == \
        ['a.yaml', 'b.yaml']
    assert overrides_count(args) == 1
    (line,) = start_events(['a.yaml'], 2, {'V_d': '1.6 m/s', 'lockstep': True})
    assert line == (INFO, 'parameters from a.yaml and 2 -p overrides: V_d 1.6 m/s, '
                          'lockstep True')
    warn, info = start_events([], 0, {'V_d': '1 m/s'})
    assert warn[0] == WARN and 'no params file given' in warn[1] and 'built-in defaults' in \
        warn[1]
    assert info == (INFO, 'parameters: V_d 1 m/s')


def test_state_events_one_line_per_change():
    """
    Check each change of docking/state gives its line and level, and no change gives none.

    Broken on purpose once: with the fault lines keyed on the stage only, a fault
    entered during stage 2 gave no line.
    """
    t = {'reason': 'started', 't': 0.0}
    assert state_events(None, ('idle', (), {'reason': 'waiting for docking/start', 't': 0.0})) \
        == [(INFO, 'stage idle at t = 0.000 s (waiting for docking/start)')]
    assert state_events(('idle', ()), ('stage1', (), t)) == \
        [(INFO, 'stage idle -> stage1 at t = 0.000 s (started)')]
    assert state_events(('stage1', ()), ('stage1', (), t)) == []
    got = state_events(('stage2', ()), ('stage2', ('usbl_timeout',), {'t': 80.0}))
    assert got == [(WARN, 'fault entered: usbl_timeout (stage stage2 latched, zero wrench) '
                          'at t = 80.000 s')]
    got = state_events(('stage2', ('usbl_timeout',)), ('stage2', (), {'t': 81.5}))
    assert got == [(INFO, 'fault left: usbl_timeout at t = 81.500 s, commanding again')]
    assert state_events(('stage2', ()), ('docked', (), {'t_dock': 154.05, 't': 154.06})) == \
        [(INFO, 'docked at t = 154.050 s')]
    for stage in ('aborted', 'declined'):
        (level, line), = state_events(('stage1', ()), (stage, (), {'reason': 'why', 't': 3.0}))
        assert level == WARN and line == f'{stage} at t = 3.000 s: why'
