"""
Compile the core's law source with numba, and pass parameters to compiled code.

`jitable` marks a pure function (math, tuples, NamedTuples only) that stays an ordinary
Python function when called from Python, so `simulate` and the ROS node run exactly the
source as written, and is compiled into any numba kernel that calls it (the batch
simulator of `core.batch`); `jitable(inline='always')` inlines it at numba IR level,
where a call would copy the scenario tuple (core.batch). Compiled code cannot take
frozen dataclasses: `as_tuple` turns a Scenario into nested NamedTuples with the same
attribute names, so the law functions read `g.K1` or `s.station.t_l` alike in both
worlds.
"""

from collections import namedtuple
from dataclasses import fields, is_dataclass

try:  # numba is needed for the batch simulator only
    from numba.extending import register_jitable
    HAVE_NUMBA = True

    from numba import types
    from numba.core.errors import TypingError
    from numba.extending import overload
    jitable = register_jitable
except ImportError:  # pragma: no cover
    HAVE_NUMBA = False

    def jitable(fn=None, **options):
        """Return fn unchanged (numba is not installed); options as register_jitable's."""
        return fn if fn is not None else (lambda f: f)

from .params import Scenario, SECTIONS


def _choice_codes():
    """Return {choice string: its index in its field's choices} over all sections."""
    codes = {}
    for cls in SECTIONS.values():
        for f in fields(cls):
            for i, c in enumerate(f.metadata.get('choices') or ()):
                if codes.setdefault(c, i) != i:  # pragma: no cover (caught by the tests)
                    raise RuntimeError(f'choice {c!r} has two codes')
    return codes


# String parameters reach compiled code as these integer codes: strings in a tuple are
# reference counted, which costs half of a law evaluation in a tight loop.
CODES = _choice_codes()


def is_choice(value, literal: str) -> bool:
    """Return whether a choice parameter (string, or its code in compiled code) is literal."""
    return value == literal


def buffer(n: int):
    """Return a work vector of n zeros: a list in Python (fast to index), an array compiled."""
    return [0.0] * n


if HAVE_NUMBA:
    import numpy as np

    @overload(buffer)
    def _buffer_compiled(n):
        return lambda n: np.zeros(n)

    @overload(is_choice)
    def _is_choice_compiled(value, literal):
        # Compare a choice code with the code of a string literal, resolved at compile time.
        if isinstance(value, types.Integer):
            if not isinstance(literal, types.StringLiteral):
                raise TypingError('is_choice: the choice must be a string literal')
            code = CODES[literal.literal_value]
            return lambda value, literal: value == code
        return lambda value, literal: value == literal


def _tuple_type(cls):
    """Return the module-level NamedTuple type mirroring dataclass cls."""
    return namedtuple(cls.__name__ + 'T', [f.name for f in fields(cls)])


# Module-level types (numba's cache pickles argument types by reference).
VehicleT = _tuple_type(SECTIONS['vehicle'])
ActuationT = _tuple_type(SECTIONS['actuation'])
StationT = _tuple_type(SECTIONS['station'])
Stage1T = _tuple_type(SECTIONS['stage1'])
Stage2T = _tuple_type(SECTIONS['stage2'])
SupervisorT = _tuple_type(SECTIONS['supervisor'])
InitialT = _tuple_type(SECTIONS['initial'])
NoiseT = _tuple_type(SECTIONS['noise'])
CurrentT = _tuple_type(SECTIONS['current'])
SimT = _tuple_type(SECTIONS['sim'])
ApproachT = _tuple_type(SECTIONS['approach'])
UsblT = _tuple_type(SECTIONS['usbl'])
SafetyT = _tuple_type(SECTIONS['safety'])
EstimatorT = _tuple_type(SECTIONS['estimator'])
ScenarioT = _tuple_type(Scenario)
_TYPES = {'Vehicle': VehicleT, 'Actuation': ActuationT, 'Station': StationT,
          'Stage1': Stage1T, 'Stage2': Stage2T, 'Supervisor': SupervisorT,
          'Initial': InitialT, 'Noise': NoiseT, 'Current': CurrentT, 'Sim': SimT,
          'Approach': ApproachT, 'Usbl': UsblT, 'Safety': SafetyT, 'Estimator': EstimatorT,
          'Scenario': ScenarioT}


def as_tuple(obj):
    """Return a parameter dataclass (or a whole Scenario) as nested NamedTuples."""
    if not is_dataclass(obj):
        return obj
    cls = _TYPES[type(obj).__name__]
    vals = []
    for f in fields(obj):
        v = getattr(obj, f.name)
        if f.metadata.get('choices'):
            v = CODES[v]
        elif isinstance(v, str):
            v = 0  # free text (a frame id) is never read by compiled code; text slows it
        vals.append(as_tuple(v))
    return cls(*vals)
