"""
The fault campaign's areas of ROS names and the DDS graph (fault_campaign.py runs them).

Each area is a function (c, fc), as in faults_trust.py. Areas:

- names: ROS names that are none, given every way a user gives one: docking_ctl
  --namespace, docking_replay --remap (in process), remap rules after --ros-args of the
  controller and the driver, the driver's heading_topic, a stray ROS argument (node
  processes): one `error:` line, exit 2, nothing else on stderr;
- dds: what DDS lets anyone do or fail: SROS2 settings a node cannot start with (no
  keystore, an enclave missing, credentials the middleware refuses: these wheels have
  no DDS-Security plugins), a second or third publisher of cmd/wrench (and a second
  controller) reported on /diagnostics and cleared when it leaves, a UDP port that Fast
  DDS may use warned at configure for domains 0 to 232, and the default port not.
"""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NODES = {'docking_controller': ['-p', 'autostart:=false'],
         'usbl_driver': ['-p', 'transport:=udp', '-p', 'port:=PORT']}


def _node_run(fc, node, ros_args, env=None, timeout=60):
    """
    Run node --ros-args BASE ros_args; return the CompletedProcess.

    The driver's port is a free one below 7000; if another program took it between the
    check and the driver's bind (its own one line), the run is tried on another port.
    """
    from ros_util import free_udp_port
    for _ in range(3):
        base = [f'port:={free_udp_port()}' if a == 'port:=PORT' else a for a in NODES[node]]
        r = fc.run([str(fc.BIN / node), '--ros-args', *base, *ros_args],
                   env=fc.env(**(env or {})), timeout=timeout)
        if 'cannot bind UDP' not in r.stderr:
            break
    return r


def names(c, fc):
    """ROS names that are none: one line, exit 2, in the tools and the node processes."""
    from auv_docking.tools import ctl, replay
    sys_path_test = str(ROOT / 'test')
    import sys
    if sys_path_test not in sys.path:
        sys.path.insert(0, sys_path_test)
    from test_node_names import REMAPS
    for ns in ('/a//b', '~x', 'a b/c', 'x/1y', 'é'):
        c.check('names', f'docking_ctl status --namespace {ns!r}',
                lambda ns=ns: fc.in_process(ctl, ['status', '--namespace', ns],
                                            ('not a ROS namespace',)))
    for rule, words in (('a:=bad name', 'not a ROS topic name'),
                        ('1a:=b', 'must not start with a number'),
                        ('a', 'expected FROM:=TO'), ('a:=', 'expected FROM:=TO'),
                        (':=b', 'expected FROM:=TO'), ('/a//b:=c', "repeated '/'"),
                        ('a:={x}', 'unknown substitution'), ('a:=b/', 'must not end')):
        c.check('names', f'docking_replay --remap {rule!r}',
                lambda r=rule, w=words: fc.in_process(replay, ['/nowhere', '--remap', r],
                                                      (w,)))
    for node in NODES:
        for rule, words in sorted(REMAPS.items()):
            def remap(node=node, rule=rule, words=words):
                r = _node_run(fc, node, ['-r', rule])
                return fc.one_line(r.stderr, r.returncode, 2, (f'--remap {rule!r}',
                                                               words.split(':')[0]))
            c.check('names', f'{node} -r {rule!r}', remap)

        def stray(node=node):
            r = _node_run(fc, node, ['stray'])
            return fc.one_line(r.stderr, r.returncode, 2, ('unknown ROS arguments',))
        c.check('names', f'{node} --ros-args ... stray', stray)
    for topic, words in (('bad name', 'must not contain characters'),
                         ('a//b', "repeated '/'"), ('"nav/{x}"', 'unknown substitution'),
                         ('9imu', 'must not start with a number'),
                         ('nav/imu/', 'must not end with')):
        def heading(topic=topic, words=words):
            r = _node_run(fc, 'usbl_driver', ['-p', f'heading_topic:={topic}'])
            return fc.one_line(r.stderr, r.returncode, 2, ('heading_topic', words))
        c.check('names', f'usbl_driver heading_topic:={topic}', heading)


def _keystore(folder: Path) -> Path:
    """Make a keystore whose enclaves hold junk instead of certificates; return it."""
    for node in NODES:
        enclave = folder / 'enclaves' / 'auv_docking' / node
        enclave.mkdir(parents=True, exist_ok=True)
        for f in ('identity_ca.cert.pem', 'cert.pem', 'key.pem', 'governance.p7s',
                  'permissions_ca.cert.pem', 'permissions.p7s'):
            (enclave / f).write_text('not a certificate\n')
    return folder


def dds(c, fc):
    """SROS2 start errors, extra cmd/wrench publishers, UDP ports that DDS may use."""
    keys = _keystore(fc.TMP / 'keystore')
    sec = {'ROS_SECURITY_ENABLE': 'true', 'ROS_SECURITY_STRATEGY': 'Enforce'}
    for node in NODES:
        for name, env, args, words in (
                ('no keystore', sec, [], 'cannot start ROS with ROS_SECURITY_ENABLE=true'),
                ('an enclave missing', dict(sec, ROS_SECURITY_KEYSTORE=str(keys)),
                 ['--enclave', '/auv_docking/other'], 'does not exist'),
                ('junk credentials', dict(sec, ROS_SECURITY_KEYSTORE=str(keys)),
                 ['--enclave', f'/auv_docking/{node}'], 'rcl: '),
                ('junk credentials, Permissive', dict(
                    sec, ROS_SECURITY_KEYSTORE=str(keys), ROS_SECURITY_STRATEGY='Permissive'),
                 ['--enclave', f'/auv_docking/{node}'], 'rcl: ')):
            def secure(node=node, env=env, args=args, words=words):
                r = _node_run(fc, node, args, env)
                errors = [ln for ln in r.stderr.splitlines() if ln.startswith('error: ')]
                ok = (r.returncode == 2 and len(errors) == 1 and words in errors[0]
                      and 'Traceback' not in r.stderr)
                return ok, f'exit {r.returncode}: {errors[0][:90] if errors else r.stderr[-90:]}'
            c.check('dds', f'{node} under SROS2: {name}', secure)
    for extra in (1, 2, 3):
        c.check('dds', f'{extra} more cmd/wrench publisher(s): WARN, then cleared',
                lambda n=extra: _wrench_publishers(n))
    c.check('dds', 'a second docking_controller: WARN, then cleared',
            lambda: _wrench_publishers(1, controller=True))
    from auv_docking.drivers.sources import dds_port_use
    from auv_docking.nodes.options import UsblDriverOptions
    from auv_docking.nodes.usbl_driver import udp_warnings
    for d in (0, 7, 56, 101, 232):
        for k, kind in ((0, 'discovery multicast'), (1, 'user multicast'),
                        (10, 'discovery unicast'), (11, 'user unicast')):
            port = 7400 + 250 * d + k
            if port > 65535:
                continue

            def warned(port=port, d=d, kind=kind):
                w = udp_warnings(UsblDriverOptions(transport='udp', port=port), ())
                ok = (len(w) == 1 and f'ROS_DOMAIN_ID {d}' in w[0] and kind in w[0]
                      and dds_port_use(port) is not None)
                return ok, w[0][:90] if w else 'no warning'
            c.check('dds', f'UDP port {port} ({kind} of domain {d}): warned', warned)

    def default_port():
        o = UsblDriverOptions(transport='udp')
        return udp_warnings(o, ()) == [] and dds_port_use(o.port) is None, f'port {o.port}'
    c.check('dds', 'the default UDP port: no Fast DDS port, no warning', default_port)


def _wrench_publishers(extra: int, controller: bool = False):
    """
    Run a controller with extra cmd/wrench publishers: WARN, counted, then cleared.

    The extra publishers are a probe's, or (controller) a second docking_controller in
    a participant of its own on the same domain.
    """
    import rclpy
    from rclpy.context import Context
    from auv_docking.nodes.docking_controller import DockingController
    from auv_docking.ros import qos
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import WrenchStamped
    from ros_util import ros_graph, wait_until
    from test_robustness_nodes import Bench, GOOD
    with ros_graph() as (ctx, add):
        b = Bench(ctx, add)
        ctx2 = second = None
        others = []
        if controller:
            ctx2 = Context()
            rclpy.init(context=ctx2, domain_id=ctx.get_domain_id())
            second = DockingController(context=ctx2, cli_args=[
                '--ros-args', '-r', '__node:=docking_controller_2'])
        else:
            others = [b.probe.create_publisher(WrenchStamped, 'cmd/wrench', qos.COMMAND)
                      for _ in range(extra)]

        def ours():
            for d in reversed(b.diags):
                for st in d.status:
                    if st.name.startswith('docking_controller:'):
                        return st, {kv.key: kv.value for kv in st.values}
            return None, {}

        def ticked_until(n):
            b.tick(**{k: GOOD[k] for k in ('left', 'right', 'twist')})
            return ours()[1].get('cmd_publishers') == str(n)
        try:
            wait_until(lambda: ticked_until(1 + extra), 30.0, f'cmd_publishers {1 + extra}')
            st, _ = ours()
            warned = st.level >= DiagnosticStatus.WARN and 'publishers on' in st.message
        finally:
            for o in others:
                b.probe.destroy_publisher(o)
            if second is not None:
                second.destroy_node()
                ctx2.try_shutdown()
        wait_until(lambda: ticked_until(1), 30.0, 'cmd_publishers back to 1')
        return warned, f'{st.message[:80]}; back to 1'


AREAS = {'names': names, 'dds': dds}
