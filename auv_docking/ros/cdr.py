"""
CDR bytes of the lockstep loop's fixed-layout messages, packed and unpacked with struct.

Published as pre-serialised bytes (`publisher.publish(raw)`) and taken by `raw=True`
subscriptions (docs/design.md, "Messages as bytes"). The encoding is what rmw_fastrtps
uses: XCDR1 little endian, a 4-byte encapsulation header 00 01 00 00, then the payload,
in which every primitive is aligned to its size relative to the payload start (byte 4).
A string is a uint32 length that counts its terminating NUL, the UTF-8 bytes, then the
NUL.

Layouts (payload offsets; L = len(frame_id) + 1):

    rosgraph_msgs/Clock    0 int32 sec, 4 uint32 nanosec
    std_msgs/Header        0 sec, 4 nanosec, 8 uint32 L, 12 frame_id, NUL
    *Stamped, Odometry     Header, [Odometry: uint32-aligned child_frame_id], then the
                           doubles from the next multiple of 8

Fast CDR leaves alignment padding uninitialised; here it is zero. Packing builds one
template bytearray per (type, frame ids) and fills stamp and values in at fixed offsets.
"""

import struct

ENCAPSULATION = b'\x00\x01\x00\x00'  # CDR_LE, no options
NS = 1_000_000_000

_STAMP = struct.Struct('<iI')  # stamp.sec [s], stamp.nanosec [ns]
_HEAD = struct.Struct('<iII')  # stamp, then the frame_id length (with its NUL)
_U32 = struct.Struct('<I')
_CLOCK = struct.Struct('<4siI')  # encapsulation, clock.sec, clock.nanosec
COVARIANCE = struct.Struct('<36d')


def _check_encapsulation(raw):
    if raw[:2] != ENCAPSULATION[:2]:
        raise ValueError(f'not little-endian CDR: encapsulation {bytes(raw[:4])!r}')


def _align(p: int, n: int) -> int:
    return (p + n - 1) & -n


class Layout:
    """
    One Header-first message type: header, optional child_frame_id, a block of doubles.

    values is the struct format (no byte order) of what pack and unpack carry, from the
    first double on; 'x' pad bytes skip (on pack: zero) fields carried as zero.
    """

    def __init__(self, type_name: str, values: str, child_frame: bool = False):
        self.type_name = type_name
        self.values = struct.Struct('<' + values)
        self.child_frame = child_frame
        self._templates = {}

    def template(self, frame_id: str = '', child_frame_id: str = ''):
        """Return the (cached) Template of this type with these frame ids."""
        key = (frame_id, child_frame_id)
        t = self._templates.get(key)
        if t is None:
            t = self._templates[key] = Template(self, frame_id, child_frame_id)
        return t

    def _values_offset(self, raw) -> tuple:
        """
        Return (t_ns, absolute offset of the first double, frame_id length with its NUL).

        Checks the encapsulation and that the strings end inside raw.
        """
        _check_encapsulation(raw)
        sec, nsec, n = _HEAD.unpack_from(raw, 4)
        p = 12 + n
        if self.child_frame:
            p = _align(p, 4)
            p += 4 + _U32.unpack_from(raw, 4 + p)[0]
        if len(raw) < 4 + p:
            raise struct.error('string past the end')
        if self.values.size:
            p = _align(p, 8)
        return sec * NS + nsec, 4 + p, n

    def unpack(self, raw) -> tuple:
        """
        Return (t_ns, values) of CDR bytes: the stamp [ns] and the tuple of doubles.

        Raises ValueError for bytes that are not this type's CDR (wrong encapsulation,
        truncated, a string running past the end).
        """
        try:
            t_ns, off, _ = self._values_offset(raw)
            return t_ns, self.values.unpack_from(raw, off)
        except struct.error:
            raise ValueError(f'{self.type_name}: malformed or truncated CDR '
                             f'({len(raw)} bytes)') from None

    def unpack_framed(self, raw) -> tuple:
        """
        Return (t_ns, values, frame_id) of CDR bytes: unpack and frames()[0] in one pass.

        Raises ValueError where unpack or frames would.
        """
        try:
            t_ns, off, n = self._values_offset(raw)
            return t_ns, self.values.unpack_from(raw, off), _string(raw, 16, n)
        except struct.error:
            raise ValueError(f'{self.type_name}: malformed or truncated CDR '
                             f'({len(raw)} bytes)') from None

    def frames(self, raw) -> tuple:
        """Return (frame_id, child_frame_id or None) of CDR bytes (ValueError if malformed)."""
        try:
            _check_encapsulation(raw)
            n = _HEAD.unpack_from(raw, 4)[2]
            frame_id = _string(raw, 16, n)
            child = None
            if self.child_frame:
                p = _align(12 + n, 4)
                child = _string(raw, 8 + p, _U32.unpack_from(raw, 4 + p)[0])
            return frame_id, child
        except struct.error:
            raise ValueError(f'{self.type_name}: malformed or truncated CDR '
                             f'({len(raw)} bytes)') from None


def _encode(s: str) -> bytes:
    """Return the CDR string bytes of s (UTF-8, NUL-terminated; length prefix apart)."""
    if '\x00' in s:
        raise ValueError(f'{s!r}: a ROS string cannot hold a NUL character')
    return s.encode('utf-8') + b'\x00'


def _string(raw, start: int, n: int) -> str:
    """Return the string of n bytes (NUL included) at start; n = 0 is the empty string."""
    if n == 0:
        return ''
    b = raw[start:start + n]
    if len(b) != n or b[-1] != 0:
        raise struct.error('string not NUL-terminated or past the end')
    return bytes(b[:-1]).decode('utf-8')  # UnicodeDecodeError is a ValueError


class Writer:
    """
    CDR bytes (little endian, after ENCAPSULATION) written field by field.

    For the messages no Layout fits (NamedValues, ros/markers' MarkerArray); alignment
    counts from the payload start, after the 4 encapsulation bytes.
    """

    __slots__ = ('b',)

    def __init__(self, head: bytes = ENCAPSULATION):
        """Start from head: the encapsulation, or bytes written before (they are copied)."""
        self.b = bytearray(head)

    def align(self, n: int):
        """Pad with zeros to a multiple of n bytes from the payload start."""
        p = len(self.b) - 4
        self.b += bytes(_align(p, n) - p)

    def put(self, st: struct.Struct, align: int, *values):
        """Write values with st, aligned to align bytes from the payload start."""
        self.align(align)
        self.b += st.pack(*values)

    def u32(self, v: int):
        """Write a uint32 (a sequence's length, or a count)."""
        self.put(_U32, 4, v)

    def stamp(self, sec: int, nanosec: int):
        """Write a builtin_interfaces/Time."""
        self.put(_STAMP, 4, sec, nanosec)

    def string(self, s: str):
        """Write a string: uint32 length with its NUL, UTF-8, NUL."""
        e = _encode(s)
        self.u32(len(e))
        self.b += e

    def doubles(self, values, count: int):
        """Write a sequence of count elements made of doubles, given flat (values)."""
        self.u32(count)
        if values:
            self.put(struct.Struct(f'<{len(values)}d'), 8, *values)

    def set_u32(self, offset: int, v: int):
        """Overwrite the uint32 at offset (a count known only later)."""
        _U32.pack_into(self.b, offset, v)

    def set_stamp(self, offset: int, stamp):
        """Overwrite the Time at offset with stamp (sec, nanosec)."""
        _STAMP.pack_into(self.b, offset, *stamp)


class Template:
    """The CDR bytes of one message with fixed frame ids; pack fills stamp and values in."""

    __slots__ = ('buf', 'offset', '_pack_values')

    def __init__(self, layout: Layout, frame_id: str = '', child_frame_id: str = ''):
        buf = bytearray(ENCAPSULATION + bytes(8))
        for s in [frame_id] + ([child_frame_id] if layout.child_frame else []):
            b = _encode(s)
            buf += bytes(_align(len(buf) - 4, 4) - (len(buf) - 4))
            buf += _U32.pack(len(b)) + b
        if layout.values.size:
            buf += bytes(_align(len(buf) - 4, 8) - (len(buf) - 4))
        self.offset = len(buf)
        buf += bytes(layout.values.size)
        self.buf = buf
        self._pack_values = layout.values.pack_into

    def pack(self, t_ns: int, *values) -> bytes:
        """Return the message's CDR bytes with stamp t_ns [ns] and the given doubles."""
        buf = self.buf
        sec, nsec = divmod(t_ns, NS)
        _STAMP.pack_into(buf, 4, sec, nsec)
        self._pack_values(buf, self.offset, *values)
        return bytes(buf)


#: std_msgs/Header: no values.
HEADER = Layout('std_msgs/msg/Header', '')
#: geometry_msgs/PointStamped: point x, y, z [m].
POINT_STAMPED = Layout('geometry_msgs/msg/PointStamped', '3d')
#: geometry_msgs/Vector3Stamped: vector x, y, z (docking/current [m/s]).
VECTOR3_STAMPED = Layout('geometry_msgs/msg/Vector3Stamped', '3d')
#: geometry_msgs/TwistStamped: linear x, y, z [m/s], angular x, y, z [rad/s].
TWIST_STAMPED = Layout('geometry_msgs/msg/TwistStamped', '6d')
#: geometry_msgs/WrenchStamped: force x, y, z [N], torque x, y, z [N m].
WRENCH_STAMPED = Layout('geometry_msgs/msg/WrenchStamped', '6d')
#: nav_msgs/Odometry: position x, y, z [m], orientation x, y, z, w, (pose covariance,
#: zero on pack, skipped on unpack), linear x, y, z [m/s], angular x, y, z [rad/s]
#: (twist covariance: the same).
ODOMETRY = Layout('nav_msgs/msg/Odometry', f'7d{COVARIANCE.size}x6d{COVARIANCE.size}x',
                  child_frame=True)
ODOM_POSE_COV = 7 * 8  # bytes from the first double of Odometry to pose.covariance
ODOM_TWIST_COV = ODOM_POSE_COV + COVARIANCE.size + 6 * 8  # ... to twist.covariance


def odometry_covariances(raw) -> tuple:
    """Return (pose.covariance, twist.covariance) of Odometry CDR bytes, 36 doubles each."""
    try:
        off = ODOMETRY._values_offset(raw)[1]
        return (COVARIANCE.unpack_from(raw, off + ODOM_POSE_COV),
                COVARIANCE.unpack_from(raw, off + ODOM_TWIST_COV))
    except struct.error:
        raise ValueError(f'{ODOMETRY.type_name}: malformed or truncated CDR '
                         f'({len(raw)} bytes)') from None


def pack_clock(t_ns: int) -> bytes:
    """Return the CDR bytes of rosgraph_msgs/Clock at t_ns [ns]."""
    sec, nsec = divmod(t_ns, NS)
    return _CLOCK.pack(ENCAPSULATION, sec, nsec)


def unpack_clock(raw) -> int:
    """Return the time [ns] of rosgraph_msgs/Clock CDR bytes (ValueError if malformed)."""
    try:
        head, sec, nsec = _CLOCK.unpack_from(raw, 0)
    except struct.error:
        raise ValueError(f'rosgraph_msgs/msg/Clock: truncated CDR ({len(raw)} bytes)') from None
    _check_encapsulation(head)
    return sec * NS + nsec


class NamedValues:
    """
    sensor_msgs/JointState bytes with fixed names: position[] per message, no velocity/effort.

    The named-vector topics (docking/errors) send the same names every step; only the
    stamp and the values change, so the bytes up to position[] are built once.
    """

    def __init__(self, names, frame_id: str = ''):
        w = Writer(ENCAPSULATION + bytes(8))  # the stamp: set by pack
        w.string(frame_id)
        w.u32(len(names))
        for s in names:
            w.string(s)
        w.u32(len(names))
        w.align(8)
        self.offset = len(w.b)
        self.values = struct.Struct(f'<{len(names)}d')
        w.b += bytes(self.values.size)
        w.u32(0)  # velocity[]
        w.u32(0)  # effort[]
        self.buf = w.b

    def pack(self, t_ns: int, values) -> bytes:
        """Return the CDR bytes stamped t_ns [ns] with position[] = values."""
        buf = self.buf
        _STAMP.pack_into(buf, 4, *divmod(t_ns, NS))
        self.values.pack_into(buf, self.offset, *values)
        return bytes(buf)


def pack_header(t_ns: int, frame_id: str) -> bytes:
    """Return std_msgs/Header bytes for a frame_id that changes (no template is cached)."""
    b = _encode(frame_id)
    return ENCAPSULATION + _STAMP.pack(*divmod(t_ns, NS)) + _U32.pack(len(b)) + b
