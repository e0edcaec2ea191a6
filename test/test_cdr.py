"""The struct CDR codec against rclpy's own serialisation, byte for byte, and bad input."""

import math
import struct

from auv_docking.ros import cdr
from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
from hypothesis import assume, given, settings, strategies as st
from nav_msgs.msg import Odometry
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

NS = 1_000_000_000
FRAME_LENGTHS = range(18)  # every alignment of the header's end, twice over
ASCII = 'abcdefghijklmnopqrstuvwxyz_/0123456789'

doubles = st.floats(allow_nan=False, width=64)
stamps = st.integers(-2**31 * NS, 2**31 * NS - 1)  # [ns], int32 seconds


def _vec(v, xyz):
    v.x, v.y, v.z = xyz


def _header(msg, t_ns, frame_id):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, NS)
    msg.header.frame_id = frame_id
    return msg


def point_msg(t_ns, frame_id, child, values):
    """Return the PointStamped of (point x, y, z)."""
    msg = _header(PointStamped(), t_ns, frame_id)
    _vec(msg.point, values)
    return msg


def twist_msg(t_ns, frame_id, child, values):
    """Return the TwistStamped of (linear x, y, z, angular x, y, z)."""
    msg = _header(TwistStamped(), t_ns, frame_id)
    _vec(msg.twist.linear, values[:3])
    _vec(msg.twist.angular, values[3:])
    return msg


def wrench_msg(t_ns, frame_id, child, values):
    """Return the WrenchStamped of (force x, y, z, torque x, y, z)."""
    msg = _header(WrenchStamped(), t_ns, frame_id)
    _vec(msg.wrench.force, values[:3])
    _vec(msg.wrench.torque, values[3:])
    return msg


def odom_msg(t_ns, frame_id, child, values, covariances=None):
    """Return the Odometry of (position 3, orientation xyzw 4, linear 3, angular 3)."""
    msg = _header(Odometry(), t_ns, frame_id)
    msg.child_frame_id = child
    _vec(msg.pose.pose.position, values[:3])
    q = msg.pose.pose.orientation
    q.x, q.y, q.z, q.w = values[3:7]
    _vec(msg.twist.twist.linear, values[7:10])
    _vec(msg.twist.twist.angular, values[10:])
    if covariances is not None:
        msg.pose.covariance, msg.twist.covariance = covariances
    return msg


def header_msg(t_ns, frame_id, child, values):
    """Return the Header."""
    msg = Header(frame_id=frame_id)
    msg.stamp.sec, msg.stamp.nanosec = divmod(t_ns, NS)
    return msg


# layout, message builder, number of values
CASES = {
    'header': (cdr.HEADER, header_msg, 0),
    'point': (cdr.POINT_STAMPED, point_msg, 3),
    'twist': (cdr.TWIST_STAMPED, twist_msg, 6),
    'wrench': (cdr.WRENCH_STAMPED, wrench_msg, 6),
    'odom': (cdr.ODOMETRY, odom_msg, 13),
}


def _align(p, n):
    return (p + n - 1) // n * n


def strings_end(raw, child: bool):
    """Return (end of the frame ids, their padding) in CDR bytes of a Header-first message."""
    pads = set()
    end = 4 + 12 + struct.unpack_from('<I', raw, 12)[0]
    if child:
        start = 4 + _align(end - 4, 4)
        pads.update(range(end, start))
        end = start + 4 + struct.unpack_from('<I', raw, start)[0]
    return end, pads


def padding(raw, child: bool, has_values: bool) -> set:
    """
    Return the byte indices of alignment padding in CDR bytes of a Header-first message.

    Fast CDR leaves them uninitialised, so only they may differ from our zeros.
    """
    end, pads = strings_end(raw, child)
    if has_values:
        pads.update(range(end, 4 + _align(end - 4, 8)))
    return pads


def assert_same_cdr(ours: bytes, theirs: bytes, pads: set):
    """Check ours equals rclpy's bytes everywhere, and is zero in the padding."""
    assert len(ours) == len(theirs)
    diff = [i for i in range(len(ours)) if ours[i] != theirs[i] and i not in pads]
    assert diff == [], (diff, ours, theirs)
    assert all(ours[i] == 0 for i in pads)


def frame_ids(n):
    """Return a strategy of frame ids of n characters."""
    return st.text(alphabet=ASCII, min_size=n, max_size=n)


@pytest.mark.parametrize('case', sorted(CASES))
@pytest.mark.parametrize('n', FRAME_LENGTHS)
@settings(max_examples=10, deadline=None)
@given(data=st.data())
def test_pack_is_rclpy_serialisation(case, n, data):
    """Check pack() gives serialize_message()'s bytes for random stamps, values and frames."""
    layout, build, n_values = CASES[case]
    t_ns = data.draw(stamps)
    frame_id = data.draw(frame_ids(n))
    child = data.draw(frame_ids((n * 7) % 18)) if layout.child_frame else ''
    values = data.draw(st.tuples(*[doubles] * n_values))
    msg = build(t_ns, frame_id, child, values)
    theirs = serialize_message(msg)
    ours = layout.template(frame_id, child).pack(t_ns, *values)
    assert_same_cdr(ours, theirs, padding(theirs, layout.child_frame, n_values > 0))
    assert deserialize_message(ours, type(msg)) == msg


@pytest.mark.parametrize('case', sorted(CASES))
@pytest.mark.parametrize('n', FRAME_LENGTHS)
@settings(max_examples=10, deadline=None)
@given(data=st.data())
def test_unpack_reads_rclpy_serialisation(case, n, data):
    """Check unpack() and frames() return the stamp, numbers and frames that went in."""
    layout, build, n_values = CASES[case]
    t_ns = data.draw(stamps)
    frame_id = data.draw(frame_ids(n))
    child = data.draw(frame_ids((n * 5 + 3) % 18)) if layout.child_frame else ''
    values = data.draw(st.tuples(*[doubles] * n_values))
    raw = serialize_message(build(t_ns, frame_id, child, values))
    assert layout.unpack(raw) == (t_ns, values)
    assert layout.frames(raw) == (frame_id, child if layout.child_frame else None)


@settings(max_examples=50, deadline=None)
@given(t_ns=stamps, values=st.tuples(*[doubles] * 13),
       cov=st.tuples(*[st.tuples(*[doubles] * 36)] * 2))
def test_odometry_covariances_read_and_zero_on_pack(t_ns, values, cov):
    """Check odometry_covariances() reads both matrices; unpack() skips them; pack zeroes."""
    raw = serialize_message(odom_msg(t_ns, 'odom', 'base_link', values, cov))
    assert cdr.odometry_covariances(raw) == cov
    assert cdr.ODOMETRY.unpack(raw) == (t_ns, values)
    ours = cdr.ODOMETRY.template('odom', 'base_link').pack(t_ns, *values)
    assert cdr.odometry_covariances(ours) == ((0.0,) * 36, (0.0,) * 36)


def test_non_ascii_frame_id_counts_utf8_bytes():
    """Check a frame id with multi-byte UTF-8 characters: length in bytes, same CDR."""
    frame_id = 'caméra_ü'
    msg = point_msg(3 * NS + 5, frame_id, '', (1.0, -2.0, 0.5))
    theirs = serialize_message(msg)
    ours = cdr.POINT_STAMPED.template(frame_id).pack(3 * NS + 5, 1.0, -2.0, 0.5)
    assert_same_cdr(ours, theirs, padding(theirs, False, True))
    assert cdr.POINT_STAMPED.frames(theirs) == (frame_id, None)


def test_nan_and_negative_stamp_round_trip():
    """Check NaN values and a stamp before the epoch survive pack and unpack."""
    t_ns = -1_500_000_000  # sec -2, nanosec 500000000
    raw = cdr.TWIST_STAMPED.template('base_link').pack(t_ns, math.nan, 1.0, 0, 0, 0, 2.0)
    msg = deserialize_message(raw, TwistStamped)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (-2, 500_000_000)
    t, v = cdr.TWIST_STAMPED.unpack(raw)
    assert t == t_ns and math.isnan(v[0]) and v[1:] == (1.0, 0.0, 0.0, 0.0, 2.0)


@settings(max_examples=200, deadline=None)
@given(t_ns=st.integers(0, 2**31 * NS - 1))
def test_clock_is_rclpy_serialisation(t_ns):
    """Check pack_clock() and unpack_clock() against rosgraph_msgs/Clock."""
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(t_ns, NS)
    raw = serialize_message(msg)
    assert cdr.pack_clock(t_ns) == raw
    assert cdr.unpack_clock(raw) == t_ns


def _valid(case):
    layout, build, n_values = CASES[case]
    return layout, serialize_message(build(12 * NS + 34, 'base_link', 'child_frame',
                                           tuple(float(i) for i in range(n_values))))


@pytest.mark.parametrize('case', sorted(CASES))
def test_every_truncation_raises_value_error(case):
    """Check each proper prefix of a valid message is rejected with ValueError."""
    layout, raw = _valid(case)
    end = strings_end(raw, layout.child_frame)[0]
    for n in range(len(raw)):
        with pytest.raises(ValueError):
            layout.unpack(raw[:n])
        with pytest.raises(ValueError):
            layout.unpack_framed(raw[:n])
        if n < end:
            with pytest.raises(ValueError):
                layout.frames(raw[:n])
    for n in range(len(cdr.pack_clock(1))):
        with pytest.raises(ValueError):
            cdr.unpack_clock(cdr.pack_clock(1)[:n])


@pytest.mark.parametrize('case', sorted(CASES))
def test_malformed_bytes_raise_value_error(case):
    """Check big-endian data, a string past the end, and a missing NUL are rejected."""
    layout, raw = _valid(case)
    with pytest.raises(ValueError, match='little-endian'):
        layout.unpack(b'\x00\x00' + raw[2:])
    with pytest.raises(ValueError):
        layout.frames(b'\x00\x00' + raw[2:])
    huge = raw[:12] + struct.pack('<I', 2**32 - 1) + raw[16:]
    with pytest.raises(ValueError):
        layout.unpack(huge)
    with pytest.raises(ValueError):
        layout.frames(huge)
    no_nul = raw[:16 + 9] + b'x' + raw[16 + 10:]  # 'base_link' + NUL -> 'base_linkx'
    with pytest.raises(ValueError):
        layout.frames(no_nul)
    for bad in (b'\x00\x00' + raw[2:], huge, no_nul):
        with pytest.raises(ValueError):
            layout.unpack_framed(bad)
    assert layout.unpack_framed(raw) == (*layout.unpack(raw), layout.frames(raw)[0])
    with pytest.raises(ValueError):
        cdr.unpack_clock(b'\x00\x00' + cdr.pack_clock(1)[2:])


@pytest.mark.parametrize('case', sorted(CASES))
@settings(max_examples=300, deadline=None)
@given(raw=st.binary(max_size=800))
def test_random_bytes_give_value_error_or_numbers(case, raw):
    """Check arbitrary bytes never raise anything but ValueError."""
    layout = CASES[case][0]
    for fn in (layout.unpack, layout.frames, cdr.unpack_clock, cdr.odometry_covariances):
        for data in (raw, cdr.ENCAPSULATION + raw):
            try:
                fn(data)
            except ValueError:
                pass


@settings(max_examples=100, deadline=None)
@given(t_ns=st.integers(0, 2**31 * NS - 1), x=st.tuples(*[doubles] * 6),
       frame=frame_ids(9))
def test_convert_cdr_helpers_agree_with_the_message_helpers(t_ns, x, frame):
    """Check each convert.*_cdr / *_of_cdr pair means what its message counterpart means."""
    from auv_docking.ros import convert

    def same(raw, msg):
        assert deserialize_message(raw, type(msg)) == msg
    x = x[:2] + (math.remainder(x[2], 2 * math.pi) if math.isfinite(x[2]) else 0.0,) + x[3:]
    same(convert.twist_cdr(*x[3:], t_ns, frame), convert.twist_msg(*x[3:], t_ns, frame))
    assert convert.twist_of_cdr(convert.twist_cdr(*x[3:], t_ns, frame)) == (t_ns, x[3:], frame)
    same(convert.wrench_cdr(x[3:], t_ns, frame), convert.wrench_msg(x[3:], t_ns, frame))
    assert convert.wrench_of_cdr(convert.wrench_cdr(x[3:], t_ns)) == (t_ns, x[3:])
    same(convert.point_cdr(x[:2], t_ns, frame), convert.point_msg(x[:2], t_ns, frame))
    same(convert.point_cdr(x[:3], t_ns, frame), convert.point_msg(x[:3], t_ns, frame))
    assert convert.point_of_cdr(convert.point_cdr(x[:2], t_ns, frame)) == (t_ns, x[:2], frame)
    same(convert.odom_cdr(x, t_ns), convert.odom_msg(x, t_ns))
    raw = serialize_message(convert.odom_msg(x, t_ns))
    assert convert.odom_of_cdr(raw) == (t_ns, convert.odom_of(convert.odom_msg(x, t_ns)))
    header = Header(frame_id=frame, stamp=convert.to_time(t_ns))
    same(convert.header_cdr(t_ns, frame), header)
    assert convert.header_of_cdr(serialize_message(header)) == t_ns
    for msg in (header, convert.point_msg(x[:2], t_ns, frame), convert.odom_msg(x, t_ns)):
        raw = serialize_message(msg)
        assert cdr.HEADER.unpack_framed(raw) == (t_ns, (), getattr(msg, 'header', msg).frame_id)
        assert convert.header_of_cdr(raw) == t_ns
    assert convert.clock_of_cdr(convert.clock_cdr(t_ns)) == t_ns


@settings(max_examples=60, deadline=None)
@given(names=st.lists(st.text(alphabet='abcxyz_0123', max_size=9), max_size=12),
       data=st.data(), t_ns=st.integers(0, 2**40))
def test_named_values_decode_as_the_joint_state_rclpy_reads(names, data, t_ns):
    """Check NamedValues bytes deserialise with rclpy to the same JointState."""
    from auv_docking.ros.cdr import NamedValues
    from sensor_msgs.msg import JointState
    vals = data.draw(st.lists(st.floats(allow_nan=False), min_size=len(names),
                              max_size=len(names)))
    raw = NamedValues(names).pack(t_ns, vals)
    m = deserialize_message(raw, JointState)
    assert list(m.name) == names and list(m.position) == vals
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == divmod(t_ns, 10**9)
    assert not m.velocity and not m.effort
    assert deserialize_message(serialize_message(m), JointState) == m


@settings(max_examples=40, deadline=None)
@given(frame=st.text(max_size=40), t_ns=st.integers(0, 2**40))
def test_pack_header_decodes_as_rclpy_reads_it(frame, t_ns):
    """Check pack_header (changing frame ids, no cache) against rclpy's deserialiser."""
    from auv_docking.ros.cdr import pack_header
    assume('\x00' not in frame)  # refused: test_nul_in_a_string_is_refused_everywhere
    m = deserialize_message(pack_header(t_ns, frame), Header)
    assert m.frame_id == frame and (m.stamp.sec, m.stamp.nanosec) == divmod(t_ns, 10**9)


def test_nul_in_a_string_is_refused_everywhere():
    from auv_docking.ros.cdr import NamedValues, pack_header
    for make in (lambda: pack_header(0, 'a\x00b'), lambda: NamedValues(['x\x00']),
                 lambda: NamedValues(['x'], frame_id='\x00')):
        with pytest.raises(ValueError, match='NUL'):
            make()


def test_error_peaks_read_at_the_offsets_as_rclpy_decodes():
    """
    Check harness.error_peaks reads the controller's errors as rclpy decodes them.

    Its docking/errors bytes are read at the values' offsets; a message of another
    layout is decoded by rclpy. Broken on purpose once: the offsets taken one double early
    (tau_u for tau_v) failed.
    """
    import random
    from auv_docking.harness import error_peaks
    from auv_docking.core.onboard.runtime import ERROR_NAMES
    from sensor_msgs.msg import JointState
    rng = random.Random(11)
    pack = cdr.NamedValues(ERROR_NAMES)
    raws = [pack.pack(k * 10_000_000, [rng.uniform(-5e4, 5e4) for _ in ERROR_NAMES])
            for k in range(200)]
    other = JointState(name=['tau_w_cmd', 'tau_u_cmd', 'tau_v_cmd'],
                       position=[-9e4, 1.0, 2.0])  # another layout: the largest tau_w
    other.header.frame_id = 'base_link'
    raws.insert(50, serialize_message(other))
    want = {'tau_u': 0.0, 'tau_v': 0.0, 'tau_w': 0.0}
    for raw in raws:
        msg = deserialize_message(raw, JointState)
        for k in want:
            want[k] = max(want[k], abs(msg.position[list(msg.name).index(k + '_cmd')]))
    assert error_peaks(raws) == want and want['tau_w'] == 9e4
    assert error_peaks([]) == {'tau_u': 0.0, 'tau_v': 0.0, 'tau_w': 0.0}
