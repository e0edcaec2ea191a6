"""
Parser for EvoLogics S2C ``USBLLONG`` notifications.

In AT command mode the modem prefixes asynchronous notifications with
``+++AT:<len>:`` where ``<len>`` is the length of what follows (checked here);
in other modes the bare notification is seen. Payload, 17 comma-separated tokens::

    USBLLONG,<current time>,<measurement time>,<remote address>,
             <X>,<Y>,<Z>,<E>,<N>,<U>,<roll>,<pitch>,<yaw>,
             <propagation time>,<rssi>,<integrity>,<accuracy>

====  ==================  ==================================================
 #    token               meaning
====  ==================  ==================================================
 1    current time        [s] device system time when the line was written
 2    measurement time    [s] device system time of the acoustic measurement
 3    remote address      address of the remote modem (kept as a string)
 4-6  X, Y, Z             [m] target in the USBL device's own frame
 7-9  E, N, U             [m] target in east/north/up, device attitude removed
 10-  roll, pitch, yaw    [rad] attitude of the device (its AHRS)
 12
 13   propagation time    [us] one-way acoustic travel time
 14   rssi                [dB] received signal strength
 15   integrity           signal integrity level (weak link below ~100)
 16   accuracy            [m] accuracy of the fix
====  ==================  ==================================================

Frames. X/Y/Z is right-handed with Z up, and the device angles are z-y'-x''
Euler angles in ENU with yaw measured counter-clockwise from east:
``(E, N, U) = Rz(yaw) Ry(pitch) Rx(roll) (X, Y, Z)``, which holds to 1e-4 m on both
public sample lines (docs/usbl_formats.md; the tests check it), and the range
|XYZ| equals propagation time x ~1500 m/s, which fixes the unit [us] and one-way
travel. Where X points on the housing is the device manual's business: put it
in ``frames.Mounting``. By default the parser returns X/Y/Z as 'device_body';
with ``use_enu`` it returns E/N/U as 'enu' (then rotate with the vehicle yaw,
already ENU-style, no compass conversion needed).

Sources: docs/usbl_formats.md ("Sources").
"""

from dataclasses import dataclass
import math

from auv_docking.drivers.fix import ascii_digits, finite_float, ParseError, UsblFix

KEYWORD = 'USBLLONG,'
N_TOKENS = 17
_ANGLE_LIMIT = 2.0 * math.pi + 1e-6  # [rad] devices print angles within one turn


@dataclass(frozen=True)
class UsbllongConfig:
    """
    What the USBLLONG parser accepts.

    use_enu : return the motion-compensated E/N/U ('enu') instead of X/Y/Z.
    max_range : [m] bound on |X|, |Y|, |Z| (and E/N/U).
    min_integrity : reject fixes with a lower signal integrity ('status_invalid');
        0 accepts all.
    """

    use_enu: bool = False
    max_range: float = 10000.0  # [m]
    min_integrity: float = 0.0

    def __post_init__(self):
        """Validate the numeric fields, naming the bad one."""
        if not math.isfinite(self.max_range) or self.max_range <= 0.0:
            raise ValueError(f'max_range must be finite and > 0 [m], got {self.max_range}')
        if not math.isfinite(self.min_integrity) or self.min_integrity < 0.0:
            raise ValueError(f'min_integrity must be finite and >= 0, got {self.min_integrity}')


DEFAULT_CONFIG = UsbllongConfig()


def strip_at_prefix(line: str) -> str:
    """Remove a ``+++AT:<len>:`` prefix (checking <len>) and return the notification."""
    text = line.strip()
    if not text.startswith('+++AT'):
        return text
    rest = text[5:]
    if not rest.startswith(':'):
        return rest  # '+++AT' without a length field
    length_text, sep, payload = rest[1:].partition(':')
    if not sep or not ascii_digits(length_text):
        raise ParseError('garbage', f'bad AT prefix {text[:16]!r}')
    if int(length_text) != len(payload):
        raise ParseError('length', f'prefix says {length_text}, payload has {len(payload)}')
    return payload


def _tokens(line: str) -> list:
    """Return the 17 USBLLONG tokens or raise ParseError."""
    payload = strip_at_prefix(line)
    if not payload.startswith(KEYWORD):
        if payload[:1].isalpha() and payload.split(',', 1)[0].isupper():
            raise ParseError('not_a_fix', payload[:16])
        raise ParseError('garbage', 'no USBLLONG keyword')
    tokens = payload.split(',')
    if len(tokens) != N_TOKENS:
        reason = 'truncated' if len(tokens) < N_TOKENS else 'garbage'
        raise ParseError(reason, f'{len(tokens)} tokens')
    return tokens


def _vector(tokens: list, first: int, names: str, limit: float) -> tuple:
    """Parse three consecutive numeric tokens, each bounded by ``limit``."""
    values = tuple(finite_float(tokens[first + i], names[i]) for i in range(3))
    if max(abs(v) for v in values) > limit:
        raise ParseError('out_of_range', f'{names}={values}, limit {limit}')
    return values


def parse_usbllong(line: str, config: UsbllongConfig = DEFAULT_CONFIG) -> UsblFix:
    """Parse one USBLLONG line into a UsblFix; raise ParseError to reject it."""
    tok = _tokens(line)
    t_now = finite_float(tok[1], 'current time')
    t_meas = finite_float(tok[2], 'measurement time')
    if t_meas < 0.0 or t_now < 0.0 or t_meas > t_now + 1e-3:
        raise ParseError('out_of_range', f'current time {t_now}, measurement time {t_meas}')
    address = tok[3]
    if not ascii_digits(address):
        raise ParseError('empty_field' if not address else 'bad_number', f'address={address!r}')
    xyz = _vector(tok, 4, 'XYZ', config.max_range)
    enu = _vector(tok, 7, 'ENU', config.max_range)
    _vector(tok, 10, 'rpy', _ANGLE_LIMIT)
    prop_us = finite_float(tok[13], 'propagation time')
    if not 0.0 <= prop_us < 60e6:
        raise ParseError('out_of_range', f'propagation time {prop_us} us')
    finite_float(tok[14], 'rssi')
    integrity = finite_float(tok[15], 'integrity')
    accuracy = finite_float(tok[16], 'accuracy')
    if accuracy < 0.0:
        raise ParseError('out_of_range', f'accuracy={accuracy}')
    if integrity < config.min_integrity:
        raise ParseError('status_invalid', f'integrity {integrity} < {config.min_integrity}')
    position, frame = (enu, 'enu') if config.use_enu else (xyz, 'device_body')
    return UsblFix(source=address, position_device=position, frame=frame,
                   t_measure=t_meas, t_device_now=t_now, accuracy=accuracy,
                   travel_time=prop_us * 1e-6, fmt='usbllong')
