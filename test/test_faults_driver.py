"""
The USBL driver at its edges: exclusive UDP port, kernel drops, TCP errors, silence.

Broken on purpose once: with SO_REUSEADDR back in UdpTransport.open the second-binder
tests pass the bind and fail; without SO_RXQ_OVFL the drop counter stays 0; without
failed_connects/last_error in the TCP client the refused-connection test sees
failed_opens 0 and no text; without the stale_after_s check a silent peer stays OK.
"""

import socket

from auv_docking.core.params import ParameterError
from auv_docking.drivers.transports import Backoff, TcpClientTransport, UdpTransport
from auv_docking.nodes.usbl_driver import UsblDriver
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_util import collector, next_domain_id, ros_graph, wait_until

LINE = b'$PSIMSSB,,B01,A,,C,H,M,1.0,2.0,3.0,0.1,T,0.1,*00\r\n'


def _free_port(kind=socket.SOCK_DGRAM) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(('127.0.0.1', 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_a_second_udp_binder_fails_loudly():
    """Check the UDP bind is exclusive: the second transport on the port raises."""
    first = UdpTransport('127.0.0.1', 0)
    first.open()
    try:
        second = UdpTransport('127.0.0.1', first.address[1])
        with pytest.raises(OSError):
            second.open()
        assert not second.is_connected
    finally:
        first.close()


def test_kernel_drops_are_counted():
    """Check a flood into a small receive buffer: SO_RXQ_OVFL counts the dropped ones."""
    t = UdpTransport('127.0.0.1', 0)
    t.open()
    t._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for _ in range(2000):
            tx.sendto(LINE, t.address)
        got = 0
        while t.read(0.05):
            got += 1
        tx.sendto(LINE, t.address)  # the count rides on the datagrams queued after drops
        assert t.read(1.0) == LINE
        assert 0 < got < 2000 and got + t.kernel_drops == 2000, (got, t.kernel_drops)
    finally:
        tx.close()
        t.close()


def test_tcp_connect_failures_are_counted_with_their_text():
    """Check a refused connection: counted, and the error text kept."""
    port = _free_port(socket.SOCK_STREAM)
    c = TcpClientTransport('127.0.0.1', port, Backoff(0.0, 1.0, 0.0))
    c.open()
    c.read(0.01)
    assert c.failed_connects >= 2 and 'refused' in c.last_error.lower(), c.last_error
    c.close()


def _driver(ctx, **params):
    params.setdefault('diagnostics_period_s', 0.1)
    over = [Parameter(k, value=v) for k, v in params.items()]
    return UsblDriver(context=ctx, parameter_overrides=over)


def test_a_second_udp_driver_on_the_port_fails_at_start():
    """Check a second usbl_driver on a taken UDP port fails at start naming the port."""
    holder = UdpTransport('127.0.0.1', 0)
    holder.open()
    ctx = Context()
    rclpy.init(context=ctx, domain_id=next_domain_id())
    try:
        with pytest.raises(ParameterError, match=f'cannot bind UDP 127.0.0.1:'
                                                 f'{holder.address[1]}'):
            _driver(ctx, transport='udp', port=holder.address[1]).destroy_node()
    finally:
        holder.close()
        ctx.try_shutdown()


@pytest.mark.parametrize('params, words', [
    ({'transport': 'udp', 'host': 'no.such.host.invalid'}, "host 'no.such.host.invalid'"),
    ({'transport': 'udp', 'host': '999.1.1.1'}, "host '999.1.1.1'"),
    ({'transport': 'serial', 'serial_port': 'carrier://pigeon'}, 'no pyserial URL handler'),
])
def test_an_unusable_host_or_url_fails_at_start(params, words):
    """Check a host that cannot resolve or a serial URL of no scheme fails at start."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=next_domain_id())
    try:
        with pytest.raises(ParameterError, match=words):
            _driver(ctx, **params).destroy_node()
    finally:
        ctx.try_shutdown()


def _status(diags):
    for d in reversed(diags):
        for st in d.status:
            if st.name.startswith('usbl_driver'):
                return st, {kv.key: kv.value for kv in st.values}
    return None, {}


@pytest.mark.ros
def test_tcp_refused_and_a_silent_peer_are_shown():
    """Check /diagnostics: a refused TCP link is ERROR with its text, a silent one WARN."""
    port = _free_port(socket.SOCK_STREAM)
    with ros_graph() as (ctx, add):
        drv = add(_driver(ctx, transport='tcp', port=port, reconnect_backoff_s=0.05,
                          reconnect_backoff_max_s=0.1, stale_after_s=0.5))
        probe = add(Node('probe', context=ctx))
        diags = collector(probe, DiagnosticArray, '/diagnostics', 10)

        def refused():
            st, kv = _status(diags)
            return (st is not None and st.level == DiagnosticStatus.ERROR
                    and 'refused' in st.message.lower() and int(kv['failed_opens']) >= 2)
        wait_until(refused, 20.0, 'ERROR with the connect error')
        server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        server.bind(('127.0.0.1', port))
        server.listen(1)
        try:
            wait_until(lambda: drv.link.connected, 20.0, 'connected')

            def stale():
                st, _ = _status(diags)
                return st.level == DiagnosticStatus.WARN and 'no line for' in st.message
            wait_until(stale, 20.0, 'WARN for a silent peer')
        finally:
            server.close()
