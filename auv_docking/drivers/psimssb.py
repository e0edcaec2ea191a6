"""
Parser for Kongsberg HiPAP/HPR ``$PSIMSSB`` (SSBL position) sentences.

Sentence (comma separated, NMEA ``*hh`` checksum, CR LF)::

    $PSIMSSB,hhmmss.ss,Bnn,A,err,C,H,F,x.x,y.x,d.d,acc,I,v1,v2*hh

====  ================  =====================================================
 #    field             meaning
====  ================  =====================================================
 1    time              time of the measurement, hhmmss.ss (UTC or local, as
                        set on the HiPAP)
 2    transponder code  e.g. B01, B33, M44 (kept as a string)
 3    status            A = OK, V = not OK
 4    error code        empty, or a three-character code (e.g. NRy, no reply)
 5    coordinate system C Cartesian, P polar, U UTM, R radians (D degrees seen)
 6    orientation       H vessel head up, N north up, E east
 7    software filter   M measured, F filtered, P predicted
 8-10 x, y, depth       [m]
 11   expected accuracy [m]
 12   additional info   N none, C compass, I inclinometer, D depth,
                        T time transponder -> transducer, V velocity
 13   first value       depends on 12
 14   second value      empty or transponder y inclination
====  ================  =====================================================

Axes: with C and H, x is to starboard and y forward (vessel frame), depth down;
with C and N, x is east and y north. The fix is stored right-handed, z up:

- C,H -> frame 'device_body': (forward, left, up) = (y, -x, -(depth - depth_offset)).
  HiPAP has already applied its own roll/pitch compensation and installation
  angles, so the ``Mounting`` for such output is usually a pure lever arm.
- C,N -> frame 'enu': (east, north, up) = (x, y, -(depth - depth_offset)). To bring it
  into base_link you need the vehicle heading; HiPAP and NMEA headings are compass
  headings (0 north, clockwise): ``yaw = frames.compass_heading_to_yaw(heading)``.
- P, U, R, D, and orientation E are rejected as 'unsupported'.

Depth: the public examples fit a depth below the sea surface rather than below the
transducer (e.g. the Water Linked example range sqrt(61.3^2+39.0^2+34.0^2) = 80.2 m
against T = 0.0506 s would need 1586 m/s). Set ``depth_offset`` [m] to the
transducer depth to get a device-relative z; the planar docking laws ignore z.
Additional info 'T' is read as one-way travel time [s] (inferred from the same
examples; not stated in the sources).

Sources: docs/usbl_formats.md ("Sources").
"""

from dataclasses import dataclass
from functools import reduce
import math

from auv_docking.drivers.fix import ascii_digits, finite_float, ParseError, UsblFix

HEADER = '$PSIMSSB,'
N_FIELDS = 15  # address + 14 data fields


@dataclass(frozen=True)
class PsimssbConfig:
    """
    What the PSIMSSB parser accepts.

    require_checksum : reject sentences without ``*hh``.
    accept_error_codes : error codes (e.g. {'NRy'}) tolerated with status A.
    accept_filters : software-filter flags accepted; 'P' (predicted) is not a
        measurement and is rejected by default.
    max_range : [m] bound on |x|, |y|, |depth|.
    depth_offset : [m] subtracted from the depth field before storing z = -depth.
    """

    require_checksum: bool = True
    accept_error_codes: frozenset = frozenset()
    accept_filters: frozenset = frozenset({'M', 'F'})
    max_range: float = 10000.0  # [m]
    depth_offset: float = 0.0  # [m]

    def __post_init__(self):
        """Validate the numeric fields, naming the bad one."""
        if not math.isfinite(self.max_range) or self.max_range <= 0.0:
            raise ValueError(f'max_range must be finite and > 0 [m], got {self.max_range}')
        if not math.isfinite(self.depth_offset):
            raise ValueError(f'depth_offset must be finite [m], got {self.depth_offset}')
        if not set(self.accept_filters) <= {'M', 'F', 'P'}:
            raise ValueError(f'accept_filters must be a subset of M, F, P, '
                             f'got {sorted(self.accept_filters)}')


DEFAULT_CONFIG = PsimssbConfig()


def nmea_checksum(body: str) -> str:
    """Return the NMEA checksum (XOR of the characters between '$' and '*') as 2 hex digits."""
    return '%02X' % reduce(lambda acc, ch: acc ^ ord(ch), body, 0)


def parse_time_of_day(text: str) -> float:
    """Parse hhmmss[.ss] into seconds since midnight [s]."""
    if len(text) < 6 or not ascii_digits(text[:6]):
        raise ParseError('bad_number', f'time={text!r}')
    hh, mm = int(text[0:2]), int(text[2:4])
    ss = finite_float(text[4:], 'time seconds')
    if hh > 23 or mm > 59 or not 0.0 <= ss < 61.0:  # 60.x: leap second
        raise ParseError('out_of_range', f'time={text!r}')
    return hh * 3600.0 + mm * 60.0 + ss


def _split_checked(line: str, require_checksum: bool) -> list:
    """Locate the sentence, verify its checksum and return its fields."""
    start = line.find(HEADER)
    if start < 0:
        if line.lstrip().startswith('$'):
            raise ParseError('not_a_fix', line[:12])
        raise ParseError('garbage', 'no $PSIMSSB header')
    sentence = line[start + 1:].rstrip()
    star = sentence.rfind('*')
    if star >= 0:
        body, given = sentence[:star], sentence[star + 1:]
        if len(given) != 2 or given.upper() != nmea_checksum(body):
            raise ParseError('checksum', f'given {given!r}, computed {nmea_checksum(body)}')
    elif require_checksum:
        raise ParseError('checksum', 'missing')
    else:
        body = sentence
    return body.split(',')


def _check_modes(f: list, config: PsimssbConfig) -> None:
    """Reject on status, error code, filter, and unsupported coordinate modes."""
    if f[3] == 'V':
        raise ParseError('status_invalid', f'status V, error code {f[4]!r}')
    if f[3] != 'A':
        raise ParseError('status_invalid', f'status {f[3]!r}')
    if f[4] and f[4] not in config.accept_error_codes:
        raise ParseError('error_code', f[4])
    if f[5] != 'C' or f[6] not in ('H', 'N'):
        raise ParseError('unsupported', f'coordinate system {f[5]!r}, orientation {f[6]!r}')
    if f[7] not in config.accept_filters:
        raise ParseError('status_invalid', f'software filter {f[7]!r}')


def parse_psimssb(line: str, config: PsimssbConfig = DEFAULT_CONFIG) -> UsblFix:
    """Parse one ``$PSIMSSB`` line into a UsblFix; raise ParseError to reject it."""
    f = _split_checked(line, config.require_checksum)
    if len(f) < 8:
        raise ParseError('truncated', f'{len(f)} fields')
    t_measure = parse_time_of_day(f[1])
    source = f[2]
    if not source or not (source.isascii() and source.isalnum()):
        raise ParseError('empty_field' if not source else 'garbage', f'code={source!r}')
    _check_modes(f, config)
    if len(f) != N_FIELDS:
        raise ParseError('truncated' if len(f) < N_FIELDS else 'garbage', f'{len(f)} fields')
    x = finite_float(f[8], 'x')
    y = finite_float(f[9], 'y')
    depth = finite_float(f[10], 'depth')
    lim = config.max_range
    if abs(x) > lim or abs(y) > lim or abs(depth) > lim:
        raise ParseError('out_of_range', f'x={x}, y={y}, depth={depth}, max {lim} m')
    accuracy = finite_float(f[11], 'accuracy') if f[11] else None
    if accuracy is not None and accuracy < 0.0:
        raise ParseError('out_of_range', f'accuracy={accuracy}')
    travel_time = None
    if f[12] == 'T' and f[13]:
        travel_time = finite_float(f[13], 'travel time')
        if not 0.0 <= travel_time < 60.0:
            raise ParseError('out_of_range', f'travel time={travel_time}')
    z = -(depth - config.depth_offset)
    if f[6] == 'H':
        position, frame = (y, -x, z), 'device_body'
    else:
        position, frame = (x, y, z), 'enu'
    return UsblFix(source=source, position_device=position, frame=frame,
                   t_measure=t_measure, accuracy=accuracy, travel_time=travel_time,
                   fmt='psimssb')
