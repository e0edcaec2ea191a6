"""
Fast decoding of the stamped messages evaluation and replay read, from their CDR bytes.

A thin view on `ros/cdr`, the package's one CDR codec (tested against rclpy): the
Header-first types the controller reads, by bag type name. Anything else (big-endian,
other types) goes through the rosbags typestore.
"""

import struct

from ..ros import cdr

LAYOUTS = {'geometry_msgs/msg/PointStamped': cdr.POINT_STAMPED,
           'geometry_msgs/msg/TwistStamped': cdr.TWIST_STAMPED,
           'geometry_msgs/msg/WrenchStamped': cdr.WRENCH_STAMPED}
#: number of float64 values after the header, by type
DOUBLES = {name: layout.values.size // 8 for name, layout in LAYOUTS.items()}
_BY_COUNT = {3: cdr.POINT_STAMPED, 6: cdr.TWIST_STAMPED}


def stamped_values(raw: bytes, n: int):
    """
    Return (stamp [ns], n float64 values) of a stamped message in little-endian CDR.

    Raise ValueError if raw is not little-endian CDR or is too short.
    """
    return _BY_COUNT[n].unpack(raw)


def stamp_ns(raw: bytes) -> int:
    """Return the header stamp [ns] of a message whose first field is a std_msgs/Header."""
    return cdr.HEADER.unpack(raw)[0]


_HEAD = struct.Struct('<2s2xiII')  # encapsulation, stamp sec, nanosec, frame_id length


def fast_unpacker(layout):
    """
    Return unpack(raw) -> (stamp [ns], values) of a Header-first, no-child-frame layout.

    One struct per frame_id length (the doubles at the offset `layout` computes, checked
    on the first message of each length); ValueError for anything else (big endian,
    truncated), which callers decode the slow way.
    """
    if layout.child_frame or 'x' in layout.values.format:
        return layout.unpack
    fixed = {}
    fmt = layout.values.format[1:]

    def unpack(raw):
        try:
            enc, sec, nsec, n = _HEAD.unpack_from(raw, 0)
            st = fixed.get(n)
            if st is None:
                off = 4 + ((12 + n + 7) & -8)
                if layout._values_offset(raw)[1] != off:
                    raise ValueError(f'{layout.type_name}: unexpected layout')
                st = fixed[n] = struct.Struct(f'<{off}x{fmt}')
            if enc != b'\x00\x01':
                raise ValueError(f'not little-endian CDR: encapsulation {bytes(raw[:4])!r}')
            return sec * 1_000_000_000 + nsec, st.unpack_from(raw, 0)
        except struct.error:
            raise ValueError(f'{layout.type_name}: malformed or truncated CDR '
                             f'({len(raw)} bytes)') from None
    return unpack
