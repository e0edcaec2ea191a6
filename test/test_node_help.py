"""`<node> --help`: fast, without ROS, complete, and true to what the node creates."""

from dataclasses import fields
import os
from pathlib import Path
import socket
import subprocess
import sys
import time

from auv_docking.core.params import flat_items, Scenario
from auv_docking.nodes.interfaces import NODES
import pytest
from ros_util import ros_graph

pytestmark = pytest.mark.ros
ROOT = Path(__file__).parent.parent


@pytest.mark.parametrize('name', sorted(NODES))
def test_help_exits_0_fast_without_starting_ros(tmp_path, name):
    """
    Check `<node> --help`: exit 0 in < 2 s, no ROS started, every parameter and port named.

    The console script's path must not even import rclpy or numba (seconds on a loaded
    machine). ROS_DOMAIN_ID=999 makes rclpy.init fail, so a help that started ROS exits
    non-zero; the ROS log folder must stay empty. Broken on purpose once: without the
    help check of nodes/main.py the node module was imported and the test failed.
    """
    env = dict(os.environ, ROS_DOMAIN_ID='999', ROS_LOG_DIR=str(tmp_path / 'log'))
    script = (f'import sys; from auv_docking.nodes.main import {name}; code = {name}(); '
              "heavy = [m for m in ('rclpy', 'numba') if m in sys.modules]; "
              "sys.exit(f'imported {heavy}' if heavy else code)")  # the console script
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, '-c', script, '--help'],
                       capture_output=True, text=True, timeout=30, env=env, cwd=ROOT)
    wall = time.monotonic() - t0
    assert r.returncode == 0, r.stderr
    assert wall < 2.0, f'{name} --help took {wall:.2f} s'
    # python -m of the node module answers the same, after importing the node
    r_m = subprocess.run([sys.executable, '-m', f'auv_docking.nodes.{name}', '-h'],
                         capture_output=True, text=True, timeout=60, env=env, cwd=ROOT)
    assert r_m.returncode == 0 and r_m.stdout == r.stdout, r_m.stderr
    assert not (tmp_path / 'log').exists()
    out = r.stdout
    assert out.startswith(f'usage: {name} ')
    info = NODES[name]
    for p in info.ports:
        assert f'  {p.name}  ({p.type})' in out
    for f in fields(info.options):
        assert f'\n  {f.name} (' in out
    for pname, _, f in flat_items(Scenario()):
        declared = pname in info.reads or pname.partition('.')[0] in info.reads
        assert (f'\n  {pname} (' in out) == declared, pname
    # units, ranges and defaults come from the descriptors' metadata
    if name == 'docking_controller':
        assert '\n  stage1.V_d (double [m/s], default 1; range (0.0, inf])' in out
        assert "supervisor.range_source (string, default 'measured'; one of measured, true)" \
            in out


def _udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _node(name, ctx):
    if name == 'docking_controller':
        from auv_docking.nodes.docking_controller import DockingController
        return DockingController(context=ctx, cli_args=['--ros-args', '-p', 'lockstep:=true'])
    if name == 'plant_simulator':
        from auv_docking.nodes.plant_simulator import PlantSimulator
        return PlantSimulator(context=ctx)
    if name == 'usbl_simulator':
        from auv_docking.nodes.usbl_simulator import UsblSimulator
        return UsblSimulator(context=ctx)
    from auv_docking.nodes.usbl_driver import UsblDriver
    return UsblDriver(context=ctx, cli_args=['--ros-args', '-p', 'transport:=udp', '-p',
                                             f'port:={_udp_port()}'])


def _ours(names_types, node_name):
    """Return {name: type} without the ROS-wide topics/services every node has."""
    skip = ('/rosout', '/parameter_events')
    out = {}
    for n, types in names_types:
        if n in skip or n.startswith(f'/{node_name}/'):
            continue
        out[n.lstrip('/') if n != '/clock' and n != '/diagnostics' else n] = types[0]
    return out


@pytest.mark.parametrize('name', sorted(NODES))
def test_help_table_is_what_the_node_creates(name):
    """
    Check nodes/interfaces.py against the publishers, subscriptions, services of the node.

    Broken on purpose once: a topic missing from the table (docking/markers) failed here.
    """
    with ros_graph() as (ctx, add):
        node = add(_node(name, ctx))
        info = NODES[name]
        want = {kind: {p.name: p.type for p in info.ports
                       if p.kind == kind and not p.name.startswith('~/')}
                for kind in ('pub', 'sub', 'srv')}
        own = {p.name[2:] for p in info.ports if p.name.startswith('~/')}
        mine = {n.rsplit('/', 1)[-1] for n, _ in node.get_service_names_and_types_by_node(
            name, '/') + node.get_publisher_names_and_types_by_node(name, '/')
            if n.startswith(f'/{name}/') and 'parameter' not in n and 'type_description' not in n}
        assert mine == own  # the lifecycle services and transition_event, or none
        # the parameters in the help are those the node declares (and ROS's own)
        shown = {f.name for f in fields(info.options)} | {
            p for p, _, _ in flat_items(Scenario())
            if p in info.reads or p.partition('.')[0] in info.reads}
        assert set(node._parameters) - {'use_sim_time', 'start_type_description_service'} \
            == shown
        got = {'pub': _ours(node.get_publisher_names_and_types_by_node(name, '/'), name),
               'sub': _ours(node.get_subscriber_names_and_types_by_node(name, '/'), name),
               'srv': _ours(node.get_service_names_and_types_by_node(name, '/'), name)}
        assert got == want
