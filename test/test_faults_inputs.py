"""
Configs say what they run, and every bad option value is one line and exit 2.

Broken on purpose once: with read_parameter_file returning {} for a file without a
`/**` block again, the empty-file and other-node cases run the built-in scenario (exit
0); without the folder check in find_config, /no/such/dir/anywhere.yaml runs the
packaged file; with `type=float` back on --poll, `--poll nan` leaves a bag folder and a
traceback-free but misleading "cannot convert float NaN" line; without the size check,
the 2 MB node case takes rcl's parser over the 60 s timeout.
"""

import os
from pathlib import Path
import subprocess
import sys

from auv_docking.tools import montecarlo, record, replay, scenario, sim
import pytest

ROOT = Path(__file__).resolve().parent.parent
NAN_CASES = {
    'montecarlo --ring 0,inf': (montecarlo, ['--ring', '0,inf']),
    'montecarlo --ring nan,5': (montecarlo, ['--ring', 'nan,5']),
    'montecarlo --runs 0': (montecarlo, ['--runs', '0']),
    'montecarlo --seed -1': (montecarlo, ['--seed', '-1']),
    'montecarlo --workers 0': (montecarlo, ['--workers', '0']),
    'replay --wait-timeout nan': (replay, ['bag', '--wait-timeout', 'nan']),
    'replay --clock nan': (replay, ['bag', '--clock', 'nan']),
    'replay --clock -1': (replay, ['bag', '--clock', '-1']),
    'replay --rate inf': (replay, ['bag', '--rate', 'inf']),
    'replay --rate 0': (replay, ['bag', '--rate', '0']),
    'replay --handshake-timeout nan': (replay, ['bag', '--handshake-timeout', 'nan']),
    'replay --wait-for-subscribers -1': (replay, ['bag', '--wait-for-subscribers', '-1']),
    'replay --domain-id 300': (replay, ['bag', '--domain-id', '300']),
    'record --poll 1e-9': (record, ['-o', 'OUT', '--poll', '1e-9']),
    'record --poll nan': (record, ['-o', 'OUT', '--poll', 'nan']),
    'record --wait inf': (record, ['-o', 'OUT', '--wait', 'inf']),
    'record --domain-id 300': (record, ['-o', 'OUT', '--domain-id', '300']),
    'record --domain-id -1': (record, ['-o', 'OUT', '--domain-id', '-1']),
    'scenario --timeout nan': (scenario, ['--timeout', 'nan']),
    'scenario --timeout 0': (scenario, ['--timeout', '0']),
    'scenario --domain-id 300': (scenario, ['--domain-id', '300']),
    'sim --set safety.frame_id=': (sim, ['--set', 'safety.frame_id=']),
    'sim --set stage1.V_d=nan': (sim, ['--set', 'stage1.V_d=nan']),
    'sim --set safety.max_stamp_ahead=-1': (sim, ['--set', 'safety.max_stamp_ahead=-1']),
    'sim --no-such-option': (sim, ['--no-such-option']),
}


@pytest.mark.parametrize('case', sorted(NAN_CASES))
def test_bad_option_value_is_one_line_and_exit_2(case, tmp_path, capsys):
    """Check each bad value: exit 2, one `error:` line naming it, no bag folder made."""
    mod, argv = NAN_CASES[case]
    argv = [str(tmp_path / 'bag_out') if a == 'OUT' else a for a in argv]
    with pytest.raises(SystemExit) as e:
        mod.main(argv)
    out, err = capsys.readouterr()
    assert e.value.code == 2, err
    assert err.startswith('error: ') and err.count('\n') == 1, err
    word = argv[-2] if len(argv) > 1 and argv[-2] != '--set' else argv[-1]
    assert word.split('=')[0] in err, err
    assert not (tmp_path / 'bag_out').exists()


def _sim(args, tmp_path):
    return subprocess.run([sys.executable, '-m', 'auv_docking.tools.sim', *args],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)))


@pytest.mark.parametrize('text, words', [
    ('', 'no scenario in it'),
    ('# nothing here\n', 'no scenario in it'),
    ('usbl_driver:\n  ros__parameters:\n    port: 9200\n', 'only usbl_driver'),
    ('/**:\n  ros__parameters: {}\n', 'no scenario in it'),
])
def test_a_config_without_a_scenario_is_an_error_naming_it(tmp_path, capsys, text, words):
    """Check the tools refuse a file that holds no scenario (it used to run the defaults)."""
    f = tmp_path / 'c.yaml'
    f.write_text(text)
    with pytest.raises(SystemExit) as e:
        sim.main(['--config', str(f)])
    err = capsys.readouterr().err
    assert e.value.code == 2 and str(f) in err and words in err, err


def test_the_driver_example_is_no_scenario_for_the_tools(capsys):
    """Check usbl_driver_example.yaml given to docking_sim is an error naming it."""
    with pytest.raises(SystemExit):
        sim.main(['--config', 'usbl_driver_example.yaml'])
    assert 'usbl_driver_example.yaml: no scenario in it' in capsys.readouterr().err


def test_a_config_path_with_a_folder_is_never_a_packaged_file(capsys):
    """Check /no/such/dir/anywhere.yaml is not swapped for the packaged anywhere.yaml."""
    with pytest.raises(SystemExit) as e:
        sim.main(['--config', '/no/such/dir/anywhere.yaml'])
    err = capsys.readouterr().err
    assert e.value.code == 2 and "'/no/such/dir/anywhere.yaml': no such file" in err, err
    from auv_docking.config import find_config
    assert find_config('anywhere.yaml').name == 'anywhere.yaml'  # a bare name still is


def test_a_file_over_1_mb_is_refused_before_parsing(tmp_path, capsys):
    """Check the tools refuse a 2 MB parameter file at once, naming its size."""
    f = tmp_path / 'big.yaml'
    f.write_text('/**:\n  ros__parameters:\n    stage1:\n      V_d: 1.0\n' + '#' * 2_000_000)
    with pytest.raises(SystemExit):
        sim.main(['--config', str(f)])
    assert 'larger than the 1000000 bytes' in capsys.readouterr().err


def _node(tmp_path, *ros_args, exe='auv_docking.nodes.docking_controller', timeout=60):
    from ros_util import next_domain_id
    env = dict(os.environ, PYTHONPATH=str(ROOT), ROS_DOMAIN_ID=str(next_domain_id()),
               ROS_LOG_DIR=str(tmp_path / 'log'), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    return subprocess.run([sys.executable, '-m', exe, '--ros-args', *ros_args],
                          capture_output=True, text=True, timeout=timeout, env=env)


def _one_error_line(r) -> str:
    assert r.returncode == 2, r.stderr
    assert 'Traceback' not in r.stderr, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith('error: '), r.stderr  # nothing else
    return lines[0]


@pytest.mark.ros
@pytest.mark.parametrize('case', ['empty', 'other node', 'driver example', 'big', 'frame',
                                  'use_sim_time', 'safety frame'])
def test_the_node_refuses_what_it_would_silently_ignore(tmp_path, case):
    """
    Check docking_controller: each case is one error line and exit 2 at start.

    Nothing else on stderr: with the params-file check after the node's construction, a
    managed node logged "parameters from FILE" at INFO before the error (broken once on
    purpose: moving the check out of ManagedNode.start again failed 'empty', 'other node'
    and 'driver example').
    """
    f = tmp_path / 'p.yaml'
    args = ['--params-file', str(f)]
    if case == 'empty':
        f.write_text('')
        want = 'no parameters for node /docking_controller'
    elif case == 'other node':
        f.write_text('plant_simulator:\n  ros__parameters:\n    lockstep: true\n')
        want = 'only plant_simulator'
    elif case == 'driver example':
        f = ROOT / 'config' / 'usbl_driver_example.yaml'
        args = ['--params-file', str(f)]
        want = 'only usbl_driver'
    elif case == 'big':
        f.write_text('/**:\n  ros__parameters:\n    stage1:\n      V_d: 1.0\n' + '#' * 2_000_000)
        want = 'larger than the 1000000 bytes'
    elif case == 'frame':
        args = ['-p', 'safety.frame_id:=" "']
        want = 'safety.frame_id must not be empty'
    elif case == 'safety frame':
        f.write_text('/**:\n  ros__parameters:\n    safety:\n      frame_id: ""\n')
        want = 'safety.frame_id must not be empty'
    else:
        args = ['-p', 'use_sim_time:=maybe']
        want = 'use_sim_time'
    line = _one_error_line(_node(tmp_path, *args))
    assert want in line, line
    if case in ('empty', 'other node', 'driver example', 'big'):
        assert str(f) in line, line
