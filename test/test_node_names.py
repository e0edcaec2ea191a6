"""
What a node cannot start with is one error line, exit 2: bad ROS names, SROS2 settings.

Names: remap rules after --ros-args, a topic parameter, a stray ROS argument; SROS2: no
keystore, an enclave missing, credentials the middleware refuses.

Broken on purpose once each: without the check in usbl_driver's configure, 'bad name'
was rclpy's "Invalid topic name: ..." line without the parameter or the value; without
run_node's remap check, rcl logged "Failed to parse global arguments" before the line
(two lines) or, for '/a//b', said "error not set".
"""

from pathlib import Path

from auv_docking.ros.names import remap_problem
import pytest
from test_faults_inputs import _node, _one_error_line

ROOT = Path(__file__).resolve().parent.parent
REMAPS = {
    '__ns:=/bad ns': "'/bad ns': not a ROS namespace: namespace must not contain",
    '__ns:=relative': "'relative': not a ROS namespace: namespace must be absolute",
    '__node:=9x': "'9x': not a ROS node name: node name must not start with a number",
    '__name:=a-b': "'a-b': not a ROS node name",
    'cmd/wrench:=bad name': "'bad name': not a ROS topic name",
    'usbl/left:=/a//b': "'/a//b': not a ROS topic name: topic name must not contain "
                        "repeated '/'",
    'a:={x}/b': "'{x}/b': not a ROS topic name: unknown substitution",
    'bad node:a:=b': "'bad node': not a ROS node name",
}


@pytest.mark.parametrize('rule', sorted(REMAPS))
def test_remap_rules_are_checked_before_rcl(rule):
    """Check remap_problem: the rule, the bad name and rclpy's reason in one line."""
    why = remap_problem(['--ros-args', '-p', 'a:=1', '--remap', rule])
    assert why and why.startswith(f'--remap {rule!r}: {REMAPS[rule]}'), why


def test_good_rules_and_other_arguments_pass():
    """Check names rcl takes pass, and -r outside --ros-args is the program's own."""
    for rule in ('a:=b', '~/x:=y', '/abs/t:=rel', '__ns:=/auv1', '__node:=ctl2',
                 'docking_controller:cmd/wrench:=cmd2'):
        assert remap_problem(['--ros-args', '-r', rule]) is None, rule
    assert remap_problem(['-r', 'bad name:=x', '--ros-args', '--', '-r', 'x:=y z']) is None


@pytest.mark.ros
@pytest.mark.parametrize('rule', ['__ns:=/bad ns', 'cmd/wrench:=bad name', 'usbl/left:=/a//b'])
def test_the_controller_refuses_a_bad_remap_in_one_line(tmp_path, rule):
    """Check docking_controller --ros-args -r RULE: one line (no rcl log line), exit 2."""
    line = _one_error_line(_node(tmp_path, '-r', rule))
    assert line.startswith(f'error: --remap {rule!r}: {REMAPS[rule]}'), line


@pytest.mark.ros
@pytest.mark.parametrize('topic, why', [
    ('bad name', 'must not contain characters other than alphanumerics'),
    ('a//b', "must not contain repeated '/'"),
    ('"nav/{x}"', 'unknown substitution'),
])
def test_the_driver_names_a_bad_heading_topic(tmp_path, topic, why):
    """Check usbl_driver -p heading_topic:=BAD: exit 2, one line with the name and why."""
    from ros_util import free_udp_port
    r = _node(tmp_path, '-p', 'transport:=udp', '-p', f'port:={free_udp_port()}', '-p',
              f'heading_topic:={topic}', exe='auv_docking.nodes.usbl_driver')
    line = _one_error_line(r)
    assert line.startswith(f"error: heading_topic '{topic.strip(chr(34))}': not a ROS "
                           'topic name: '), line
    assert why in line.lower(), line


def _start(tmp_path, env, *ros_args):
    """Run docking_controller with ros_args and extra env; return the finished process."""
    import os
    import subprocess
    import sys
    from ros_util import next_domain_id
    env = dict(os.environ, PYTHONPATH=str(ROOT), ROS_DOMAIN_ID=str(next_domain_id()),
               ROS_LOG_DIR=str(tmp_path / 'log'), **env)
    return subprocess.run([sys.executable, '-m', 'auv_docking.nodes.docking_controller',
                           '--ros-args', '-p', 'autostart:=false', *ros_args],
                          capture_output=True, text=True, timeout=60, env=env)


@pytest.mark.ros
@pytest.mark.parametrize('case', ['no keystore', 'enclave missing', 'bad credentials',
                                  'stray argument'])
def test_a_node_that_cannot_start_says_why_in_one_line(tmp_path, case):
    """
    Check SROS2 settings a node cannot start with, and a stray --ros-args word: exit 2.

    One `error:` line and no traceback ('bad credentials': junk files in the enclave; the
    PyPI Fast DDS has no security plugins at all, a build with them refuses the files).
    Broken on purpose once: without the RCLError and UnknownROSArgsError clauses of
    run_node, 'bad credentials' and 'stray argument' ended in a traceback.
    """
    keys = tmp_path / 'keystore'
    enclave = keys / 'enclaves' / 'auv_docking' / 'docking_controller'
    enclave.mkdir(parents=True)
    for f in ('identity_ca.cert.pem', 'cert.pem', 'key.pem', 'governance.p7s',
              'permissions_ca.cert.pem', 'permissions.p7s'):
        (enclave / f).write_text('not a certificate\n')
    sec = {'ROS_SECURITY_ENABLE': 'true', 'ROS_SECURITY_STRATEGY': 'Enforce'}
    env, args, want = {
        'no keystore': (sec, (), 'cannot start ROS with ROS_SECURITY_ENABLE=true'),
        'enclave missing': (dict(sec, ROS_SECURITY_KEYSTORE=str(keys)),
                            ('--enclave', '/auv_docking/other'), 'does not exist'),
        'bad credentials': (dict(sec, ROS_SECURITY_KEYSTORE=str(keys)),
                            ('--enclave', '/auv_docking/docking_controller'), 'rcl: '),
        'stray argument': ({}, ('stray',), 'unknown ROS arguments'),
    }[case]
    r = _start(tmp_path, env, *args)
    assert r.returncode == 2 and 'Traceback' not in r.stderr, r.stderr
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith('error: ')]
    assert len(errors) == 1 and want in errors[0], r.stderr
