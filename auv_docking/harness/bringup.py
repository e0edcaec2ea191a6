"""Bring a run's graph up: spin until a condition, the controller's lifecycle transitions."""

import os
import time

from .monitor import HarnessError
from ..interrupt import Interrupted
from ..ros.service import call


def spin_until(executor, predicate, timeout_s: float, what: str, stop=None):
    """Spin until predicate() holds; raise HarnessError after timeout_s wall seconds."""
    deadline = time.monotonic() + timeout_s
    if stop is not None and stop.get('deadline') is not None:
        deadline = min(deadline, stop['deadline'])
    while not predicate():
        if stop is not None and stop['signal'] is not None:
            raise Interrupted(stop['signal'])
        if time.monotonic() > deadline:
            raise HarnessError(f'timed out after {_waited(stop, timeout_s):.3g} s waiting '
                               f'for {what}')
        executor.spin_once(timeout_sec=0.05)


def _waited(stop, timeout_s: float) -> float:
    if stop is not None and stop.get('t0') is not None:
        return time.monotonic() - stop['t0']
    return timeout_s


def waiting(executor, what: str, stop):
    """Return spin_until(predicate, timeout_s) for ros/service.call: HarnessError on timeout."""
    return lambda predicate, timeout_s: spin_until(executor, predicate, timeout_s, what,
                                                   stop) or True


def spin_until_future(executor, future, timeout_s: float, what: str):
    """Spin until future is done (the fast path: no Python loop per callback)."""
    executor.spin_until_future_complete(future, timeout_sec=timeout_s)
    if not future.done():
        raise HarnessError(f'timed out after {timeout_s:.0f} s waiting for {what}')
    exc = future.exception()
    if exc is not None:
        raise exc


def raise_if_stopped(stop: dict):
    """Raise Interrupted when a signal has been recorded in stop."""
    if stop['signal'] is not None:
        raise Interrupted(stop['signal'])


def bring_up(executor, monitor, graph, stop):
    """
    Configure and activate the managed controller over its lifecycle services.

    The harness starts it with autoactivate false, as a lifecycle manager would, so
    every run goes through the transitions over DDS.
    """
    from lifecycle_msgs.srv import ChangeState
    state = live_lifecycle_state(executor, monitor, graph, stop)
    if state != 'unconfigured':  # started with autoactivate false: someone else's node
        raise HarnessError(f'a docking_controller on ROS_DOMAIN_ID '
                           f'{os.environ.get("ROS_DOMAIN_ID", "0")} is {state}, not '
                           f'unconfigured: another graph on this domain?')
    for label in ('configure', 'activate'):
        req = ChangeState.Request()
        req.transition.label = label
        if not call(monitor.lifecycle, req, waiting(executor, f'docking_controller {label}',
                                                    stop), 30.0).success:
            raise HarnessError(f'docking_controller refused {label} (see its log)')


GET_STATE_RESEND_S = 1.0  # [s] a get_state not answered by then is sent again


def live_lifecycle_state(executor, monitor, graph, stop) -> str:
    """
    Return the lifecycle state label answered by a live docking_controller.

    A matched change_state server need not be the new controller's: a lifecycle node
    destroyed but not yet collected (docs/design.md, "Lifecycle nodes") or a hung one
    stays in the graph and never answers, and a request sent
    before the new node's server matched is lost (volatile). So get_state is asked,
    and asked again every GET_STATE_RESEND_S, until one is answered: only a live node
    answers. Its change_state endpoints are then matched too: the node creates them
    before get_state's, and DDS discovery announces a participant's endpoints in
    order on one reliable channel.
    """
    from lifecycle_msgs.srv import GetState
    client = monitor.lifecycle_state
    sent = []  # (monotonic time, future), every request so far: any answer will do

    def answered():
        if any(fut.done() for _, fut in sent):
            return True
        now = time.monotonic()
        if client.service_is_ready() and (not sent or now - sent[-1][0] >= GET_STATE_RESEND_S):
            sent.append((now, client.call_async(GetState.Request())))
        return False
    try:
        spin_until(executor, lambda: check(graph) or answered(), 60.0,
                   'the docking_controller lifecycle services', stop)
    finally:
        for _, fut in sent:
            if not fut.done():
                client.remove_pending_request(fut)
    fut = next(fut for _, fut in sent if fut.done())
    return fut.result().current_state.label


def check(graph):
    """Raise HarnessError naming a node process that has exited; else return False."""
    msg = graph.dead()
    if msg:
        raise HarnessError(msg)
    return False


def drain(executor, seconds: float = 0.2):
    """Serve callbacks for a short bounded while: the plant's last odometry after the end."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)
