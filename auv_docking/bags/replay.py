"""
Replay a bag: a pure plan (what to publish, when, where, with which QoS) and a player.

`Player` publishes the plan raw on a node.

Message i is due at wall time start + (t_i - t_0) / rate, where t_i is the time the
bag recorded it (or its header stamp with use_header_stamps) and t_0 the first one.
With a clock rate, /clock carries the bag time: at clock_hz of bag time, and at each
message's time just before the message, so a node on sim time never sees a message
from its future.
"""

from dataclasses import dataclass, field
import heapq
import threading
import time

import numpy as np

from .cdr import stamp_ns
from .msgtypes import message_class
from .qosmap import publisher_qos, rclpy_qos, subscription_qos
from .reader import BagError, matches, open_reader, reading

CLOCK_TOPIC = '/clock'
FLUSH_S = 30.0  # [s] at most, for reliable subscribers to acknowledge the last messages


@dataclass(frozen=True)
class Plan:
    """
    Messages in publishing order: times [ns], output topic index, raw CDR bytes.

    Either held (t_ns, topic_index, raw) or streamed from the bag (source: a callable
    returning an iterator of (t_ns, topic index, raw) in order; n: how many).
    """

    topics: tuple  # output topic names
    types: tuple  # their 'pkg/msg/Name' types
    qos: tuple  # their recorded offered Qos lists
    t_ns: tuple = ()
    topic_index: tuple = ()
    raw: tuple = field(default=(), repr=False)
    source: object = field(default=None, repr=False)
    n: int = 0
    skipped: tuple = ()  # 'topic [type]: why' of the selected topics not replayed

    def rows(self):
        """Return an iterator of (t_ns, topic index, raw) in publishing order."""
        if self.source is not None:
            return self.source()
        return zip(self.t_ns, self.topic_index, self.raw)

    def __len__(self):
        """Return the number of messages."""
        return self.n if self.source is not None else len(self.t_ns)


def in_order(items, times):
    """
    Yield items (an iterable, read once) sorted by times (their keys, in the same order).

    Streaming: an item is held only until every later-read item has a larger key, so a
    bag in recorded order (almost sorted) needs almost nothing in memory. Ties keep the
    bag's order.
    """
    times = np.asarray(times, dtype=np.int64)
    if len(times) == 0:
        return
    later_min = np.minimum.accumulate(times[::-1])[::-1]  # min key from i on
    later_min = np.append(later_min[1:], np.iinfo(np.int64).max).tolist()
    heap = []
    for i, item in enumerate(items):
        heapq.heappush(heap, (int(times[i]), i, item))
        while heap and heap[0][0] <= later_min[i]:
            yield heapq.heappop(heap)[2]
    while heap:
        yield heapq.heappop(heap)[2]


def parse_remaps(items) -> dict:
    """Return {from: to} from 'from:=to' strings (ValueError on anything else)."""
    out = {}
    for item in items or ():
        src, sep, dst = item.partition(':=')
        if not sep or not src or not dst:
            raise ValueError(f'--remap {item!r}: expected from:=to')
        out[_absolute(src)] = _absolute(dst)
    return out


def _absolute(topic: str) -> str:
    return topic if topic.startswith('/') else '/' + topic


def _publishable(c) -> str:
    """Return why connection c cannot be published here ('' if it can)."""
    if c.serialization_format != 'cdr':
        return f'serialization format {c.serialization_format!r}'
    try:
        message_class(c.msgtype)
    except ValueError:
        return 'type not installed'
    return ''


def _selected(conns, topics, exclude):
    """
    Return (connections to replay, 'topic [type]: why' of those skipped).

    A topic whose type has no installed message class (or that is not CDR) is skipped,
    as `ros2 bag play` skips it; BagError naming a selected topic that is missing, or
    when nothing is left to replay.
    """
    chosen = [c for c in conns if (topics is None or any(matches(c.topic, t) for t in topics))
              and not any(matches(c.topic, t) for t in exclude)]
    for t in topics or ():
        if not any(matches(c.topic, t) for c in conns):
            raise BagError(f'missing topic {t} (topics: '
                           f'{", ".join(sorted({c.topic for c in conns}))})')
    why = {c.id: _publishable(c) for c in chosen}
    skipped = tuple(f'{c.topic} [{c.msgtype}]: {why[c.id]}' for c in chosen if why[c.id])
    chosen = [c for c in chosen if not why[c.id]]
    if not chosen:
        raise BagError('no topic to replay' + (f' (skipped {"; ".join(skipped)})'
                                               if skipped else ''))
    return chosen, skipped


def topic_info(path, follow_symlinks: bool = False) -> dict:
    """Return {topic: (type, offered Qos list)} of every topic in a bag."""
    with open_reader(path, follow_symlinks=follow_symlinks) as reader:
        return {_absolute(c.topic): (c.msgtype, c.qos) for c in reader.connections}


def _header_ns(types, raw, msgtype, t_log):
    """Return the header stamp [ns] of a message (t_log if it has none or is unknown)."""
    try:
        msg = types.deserialize(raw, msgtype)
    except KeyError:
        return t_log
    h = getattr(msg, 'header', None)
    return t_log if h is None else h.stamp.sec * 1_000_000_000 + h.stamp.nanosec


def load_plan(path, topics=None, remap=None, exclude=(), use_header_stamps=False,
              stream=False, follow_symlinks: bool = False) -> Plan:
    """
    Read the chosen topics of a bag into a Plan (every failure a one-line BagError).

    stream: read only the times now and the messages while publishing, in bounded
    memory (the bag is read twice); otherwise the messages are held.
    """
    remap = remap or {}
    reader = open_reader(path, follow_symlinks=follow_symlinks)
    times = []
    with reading(path, reader):
        conns, skipped = _selected(reader.connections, topics, exclude)
        out = {}
        for c in conns:
            name = remap.get(_absolute(c.topic), _absolute(c.topic))
            if name in out and out[name][1] != c.msgtype:
                raise BagError(f'{name}: two types ({out[name][1]}, {c.msgtype})')
            out.setdefault(name, (len(out), c.msgtype, c.qos))
        index = {c.id: out[remap.get(_absolute(c.topic), _absolute(c.topic))][0] for c in conns}
        rows = []
        for conn, t_log, raw in reader.messages(connections=conns):
            t = _header_ns(reader.types, raw, conn.msgtype, t_log) if use_header_stamps \
                else t_log
            times.append(t)
            if not stream:
                rows.append((t, index[conn.id], bytes(raw)))
    if not times:
        raise BagError(f'{path}: no messages to replay')
    names = sorted(out, key=lambda n: out[n][0])
    head = (tuple(names), tuple(out[n][1] for n in names), tuple(out[n][2] for n in names))
    tail = {'skipped': skipped}
    if stream:
        times = np.asarray(times, dtype=np.int64)

        def source():
            bag = open_reader(path, follow_symlinks=follow_symlinks)
            chosen = [c for c in bag.connections if any(
                c.topic == x.topic and c.msgtype == x.msgtype for x in conns)]
            ids = {c.id: index[x.id] for c in chosen for x in conns
                   if c.topic == x.topic and c.msgtype == x.msgtype}
            with reading(path, bag):
                items = ((int(t), ids[c.id], bytes(raw)) for t, (c, _, raw)
                         in zip(times, bag.messages(connections=chosen)))
                yield from in_order(items, times)
        return Plan(*head, source=source, n=len(times), **tail)
    rows = list(in_order(rows, [r[0] for r in rows]))  # by time; ties keep the bag's order
    return Plan(*head, tuple(r[0] for r in rows), tuple(r[1] for r in rows),
                tuple(r[2] for r in rows), **tail)


def due_s(t_ns: int, t0_ns: int, rate: float) -> float:
    """Return when a message recorded at t_ns is due [s after the start] at rate."""
    return (t_ns - t0_ns) * 1e-9 / rate


def clock_ticks(t_from_ns: int, t_to_ns: int, period_ns: int) -> range:
    """Return the /clock ticks [ns] in (t_from, t_to): multiples of period_ns."""
    first = (t_from_ns // period_ns + 1) * period_ns
    return range(first, t_to_ns, period_ns)


class Player:
    """Publish a Plan raw on a node with the recorded QoS; optionally /clock."""

    def __init__(self, node, plan: Plan, rate: float = 1.0, clock_hz: float = 0.0):
        """Create the publishers (rate > 0; clock_hz 0: no /clock)."""
        if not rate > 0.0:
            raise ValueError(f'rate {rate}: must be > 0')
        if clock_hz < 0.0:
            raise ValueError(f'clock rate {clock_hz}: must be >= 0 Hz')
        self.node, self.plan, self.rate = node, plan, rate
        self.pubs = [node.create_publisher(message_class(ty), topic, publisher_qos(q))
                     for topic, ty, q in zip(plan.topics, plan.types, plan.qos)]
        self.clock_pub = self.clock_msg = None
        self.clock_period_ns = int(round(1e9 / clock_hz)) if clock_hz > 0.0 else 0
        if clock_hz > 0.0:
            from rosgraph_msgs.msg import Clock
            from ..ros.qos import CLOCK
            self.clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, CLOCK)
            self.clock_msg = Clock()
        self.published = 0
        self._idle = threading.Event()  # never set: an interruptible wait
        self.spin = None  # callable(timeout [s]) serving the node's callbacks, if any
        self.gate = None  # (trigger topic index, timeout [s]) of the handshake
        self.answered = -1  # [ns] latest stamp seen on the handshake's response topic
        self._response = threading.Event()
        self.warn = None

    def handshake(self, trigger: str, response: str, type_name: str, offered, spin=None,
                  timeout_s: float = 1.0, warn=None):
        """
        After each message on trigger, wait for one on response with its header stamp.

        Lockstep replay: the bag's sim/usbl_ready, then the controller's cmd/wrench of
        that step, so a fresh controller never falls behind and drops a fix. spin(t)
        serves the node's callbacks for up to t [s] (None: an executor elsewhere spins
        the node, and the wait ends as soon as the response arrives). When a response
        does not come within timeout_s (the controller stopped), the handshake is off.
        """
        trigger = _absolute(trigger)
        if trigger not in self.plan.topics:
            raise ValueError(f'handshake: {trigger} is not replayed')
        self.gate, self.spin, self.warn = (self.plan.topics.index(trigger), timeout_s), spin, warn
        self._spin_gate = spin or (lambda t: self._response.wait(t) and self._response.clear())
        qos = subscription_qos([rclpy_qos(q) for q in offered])
        self.node.create_subscription(message_class(type_name), response, self._on_response,
                                      qos, raw=True)

    def _on_response(self, raw: bytes):
        self.answered = max(self.answered, stamp_ns(raw))
        self._response.set()

    def _await_response(self, raw: bytes, stop) -> bool:
        t_ns, deadline = stamp_ns(raw), time.perf_counter() + self.gate[1]
        while self.answered < t_ns:
            if stop():
                return False
            if time.perf_counter() > deadline:
                if self.warn is not None:
                    self.warn(f'no response within {self.gate[1]:g} s: handshake off')
                self.gate = None
                break
            self._spin_gate(0.01)
        return True

    def subscribers_ready(self, n: int) -> bool:
        """Tell whether every replayed topic has at least n subscriptions."""
        return not self.short_of_subscribers(n)

    def short_of_subscribers(self, n: int) -> list:
        """Return the replayed topics with fewer than n subscriptions, as 'topic (k)'."""
        return [f'{topic} ({p.get_subscription_count()})'
                for topic, p in zip(self.plan.topics, self.pubs)
                if p.get_subscription_count() < n]

    def _wait(self, t_due: float, stop) -> bool:
        """Wait until perf_counter() >= t_due in slices; return False if stop() came first."""
        while not stop():
            left = t_due - time.perf_counter()
            if left <= 0.0:
                return True
            if self.spin is not None:
                self.spin(min(left, 0.05))
            else:
                self._idle.wait(min(left, 0.05))
        return False

    def _clock(self, t_ns: int):
        sec, nsec = divmod(t_ns, 1_000_000_000)
        self.clock_msg.clock.sec, self.clock_msg.clock.nanosec = sec, nsec
        self.clock_pub.publish(self.clock_msg)

    def play_once(self, stop=lambda: False) -> bool:
        """Publish the plan once with its timing; return False if stopped."""
        start = time.perf_counter()
        last_clock = t0 = None
        for t, i, raw in self.plan.rows():
            if t0 is None:
                t0 = t
            if self.clock_pub is not None and last_clock is not None and t > last_clock:
                for tick in clock_ticks(last_clock, t, self.clock_period_ns):
                    if not self._wait(start + due_s(tick, t0, self.rate), stop):
                        return False
                    self._clock(tick)
            if not self._wait(start + due_s(t, t0, self.rate), stop):
                return False
            if self.clock_pub is not None and t != last_clock:
                self._clock(t)
            last_clock = t
            self.pubs[i].publish(raw)
            self.published += 1
            if self.gate is not None and i == self.gate[0] and \
                    not self._await_response(raw, stop):
                return False
        return True

    def flush(self, timeout_s: float = FLUSH_S) -> list:
        """
        Wait until reliable subscribers acknowledged everything, timeout_s [s] in all.

        Returns the topics whose subscribers had not acknowledged every message by then
        (the process that exits loses those), in plan order; best-effort ones never.
        """
        from rclpy.duration import Duration
        end = time.monotonic() + timeout_s
        late = []
        for topic, pub in zip(self.plan.topics, self.pubs):
            left = max(0.0, end - time.monotonic())
            if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                late.append(topic)
        return late
