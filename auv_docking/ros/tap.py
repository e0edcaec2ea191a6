"""
Publication taps: a node process hands every message it publishes to the harness's bag.

In --processes mode with a bag, each node writes the serialized bytes of every message
it publishes, exactly as published, to a pipe the harness gave it (AUV_DOCKING_TAP_FD),
and the harness writes them into the one bag (`TapReader`; why not a recorder over DDS:
docs/design.md, "Taps"). The pipe blocks when full: a slow harness slows the graph down
instead of losing a message.

Stream format, one frame per message, little endian:
    u32 payload length, u16 topic index, i64 log time [ns], payload
Topic index 0xFFFF declares a topic: payload = JSON {"i", "topic", "type", "qos"}.
The log time is the sim time of the step the node is working on (the node's
`tap_time_ns()`; its clock otherwise): the receive time of a recorder that misses
nothing. Frames are buffered in the node and written when TAP_BYTES are pending, when
the oldest is TAP_AGE_S old (checked at each publication and by a steady timer) and
at exit, so a harness killed with SIGKILL (its nodes die with it) loses the last
TAP_AGE_S of the nodes' publications at most, plus what its bag writer had not flushed.
"""

import json
import os
import struct
import threading
import time

FRAME = struct.Struct('<IHq')  # payload length, topic index, log time [ns]
DECLARE = 0xFFFF
TAP_BYTES = 1 << 15  # [bytes] pending frames written at once
TAP_AGE_S = 0.1  # [s] oldest pending frame before the buffer is written
ENV_FD = 'AUV_DOCKING_TAP_FD'
SKIP = ('/parameter_events', '/rosout')  # rclpy's own, not the graph's


def type_name(msg_type) -> str:
    """Return 'pkg/msg/Name' of a generated message class."""
    return f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'


def qos_fields(q) -> list:
    """Return [history, depth, reliability, durability] of an rclpy QoSProfile (ints)."""
    return [int(q.history), int(q.depth), int(q.reliability), int(q.durability)]


class Tap:
    """The node side: frames of every tapped publication, written to a file descriptor."""

    def __init__(self, fd: int, clock_ns):
        """Write to fd (a pipe's write end); clock_ns() gives each message's log time."""
        self.fd = fd
        self.clock_ns = clock_ns
        self.buf = bytearray()
        self.since = None  # monotonic time of the oldest pending frame
        self.topics = {}
        self.closed = False
        self.lock = threading.Lock()  # the steady timer may run on another thread

    def tap(self, pub):
        """Record every message pub publishes from now on (pub.publish is wrapped)."""
        topic = pub.topic_name
        if topic in SKIP or topic.endswith('/transition_event'):
            return pub
        if topic not in self.topics:
            idx = self.topics[topic] = len(self.topics)
            decl = json.dumps({'i': idx, 'topic': topic, 'type': type_name(pub.msg_type),
                               'qos': qos_fields(pub.qos_profile)}).encode()
            with self.lock:
                self.buf += FRAME.pack(len(decl), DECLARE, 0) + decl
        idx = self.topics[topic]
        publish = pub.publish
        enabled = getattr(pub, 'is_activated', None) is not None  # a lifecycle publisher
        from rclpy.serialization import serialize_message
        pack = FRAME.pack

        def tapped(msg, pub=pub):
            publish(msg)
            if enabled and not pub.is_activated:  # not published: not recorded
                return
            raw = msg if isinstance(msg, bytes) else serialize_message(msg)
            with self.lock:
                if self.closed:
                    return
                buf = self.buf
                buf += pack(len(raw), idx, self.clock_ns())
                buf += raw
                now = time.monotonic()
                if self.since is None:
                    self.since = now
                if len(buf) >= TAP_BYTES or now - self.since >= TAP_AGE_S:
                    self._write()
        pub.publish = tapped
        return pub

    def _write(self):
        view = memoryview(self.buf)
        try:
            while view:
                n = os.write(self.fd, view)  # blocks while the pipe is full
                view = view[n:]
        except OSError:  # the harness is gone: nothing left to record for
            self.closed = True
        finally:
            view.release()
        self.buf.clear()
        self.since = None

    def flush_if_due(self):
        """Write the pending frames if the oldest is TAP_AGE_S old (call from a timer)."""
        with self.lock:
            if self.since is not None and time.monotonic() - self.since >= TAP_AGE_S \
                    and not self.closed:
                self._write()

    def close(self):
        """Write what is pending and close the descriptor (idempotent)."""
        with self.lock:
            if self.closed:
                return
            if self.buf:
                self._write()
            self.closed = True
            try:
                os.close(self.fd)
            except OSError:
                pass


def tapped_class(node_cls):
    """
    Return node_cls with every publisher tapped to the pipe in AUV_DOCKING_TAP_FD (or node_cls).

    The subclass taps the publishers its __init__ and its lifecycle transitions create
    and closes the tap on close(); a node's tap_time_ns() gives the log times.
    """
    fd = os.environ.get(ENV_FD, '')
    if not fd.isdigit():
        return node_cls

    class Tapped(node_cls):
        def __init__(self, *args, **kwargs):
            self._tap = Tap(int(fd), self._tap_clock)
            super().__init__(*args, **kwargs)
            import rclpy.clock
            self.create_timer(TAP_AGE_S / 2, self._tap.flush_if_due, clock=rclpy.clock.Clock(
                clock_type=rclpy.clock.ClockType.STEADY_TIME))

        def _tap_clock(self) -> int:
            own = getattr(self, 'tap_time_ns', None)
            return own() if own is not None else self.get_clock().now().nanoseconds

        def create_publisher(self, *args, **kwargs):
            return self._tap.tap(super().create_publisher(*args, **kwargs))

        def create_lifecycle_publisher(self, *args, **kwargs):
            return self._tap.tap(super().create_lifecycle_publisher(*args, **kwargs))

        def close(self):
            parent = getattr(super(), 'close', None)
            try:
                if parent is not None:
                    parent()
            finally:
                self._tap.close()
    Tapped.__name__ = Tapped.__qualname__ = node_cls.__name__
    return Tapped


class TapReader:
    """
    The harness side: read one node's tap stream in a thread and hand each message on.

    declare(topic, type, qos fields) -> key and write(key, t_ns, raw) are called on the
    reader's thread; the thread ends at end of stream (the node exited).
    """

    def __init__(self, fd: int, declare, write, name: str = 'tap'):
        """Start reading fd (a pipe's read end, closed at the end)."""
        self.fd, self.declare, self.write = fd, declare, write
        self.error = None
        self.frames = 0
        self.thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.thread.start()

    def _run(self):
        keys = {}
        pending = bytearray()
        size = FRAME.size
        try:
            while True:
                chunk = os.read(self.fd, 1 << 16)
                if not chunk:
                    break
                pending += chunk
                at = 0
                n = len(pending)
                while n - at >= size:
                    length, idx, t_ns = FRAME.unpack_from(pending, at)
                    end = at + size + length
                    if end > n:
                        break
                    payload = bytes(pending[at + size:end])
                    at = end
                    if idx == DECLARE:
                        d = json.loads(payload)
                        keys[d['i']] = self.declare(d['topic'], d['type'], d['qos'])
                    else:
                        self.write(keys[idx], t_ns, payload)
                        self.frames += 1
                del pending[:at]
            if pending:
                self.error = f'{len(pending)} bytes of a cut frame at the end'
        except Exception as e:  # noqa: B902 - reported by the harness, never lost silently
            self.error = f'{type(e).__name__}: {e}'
        finally:
            os.close(self.fd)

    def join(self, timeout_s: float | None = None) -> bool:
        """Wait for the end of the stream; return whether it ended."""
        self.thread.join(timeout_s)
        return not self.thread.is_alive()
