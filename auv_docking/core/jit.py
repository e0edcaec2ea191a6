"""
Compile the core's law source with numba, and pass parameters to compiled code.

`jitable` marks a pure function (math, tuples, NamedTuples only) that stays an ordinary
Python function when called from Python, so `simulate` and the ROS node run exactly the
source as written, and is compiled into any numba kernel that calls it (the batch
simulator of `core.sim.batch`); `jitable(inline='always')` inlines it at numba IR level,
where a call would copy the scenario tuple (core.sim.batch). Compiled code cannot take
frozen dataclasses: `as_tuple` turns a Scenario into nested NamedTuples with the same
attribute names, so the law functions read `g.K1` or `s.station.t_l` alike in both
worlds.

A section with an enabled type in `_ON` (the current estimator) reaches compiled code
with a NamedTuple type per value of its `enabled` flag, so `is_enabled` of it is a
constant there: numba compiles a kernel for each value from the one source, and LLVM
drops the code of the other value. `specialise` goes further for a function with a
version per value: only the chosen one is typed and compiled.

Compiled, math.hypot of two floats is the libm `hypot` declared pure and speculatable
(`_hypot_pure`, as numba declares atan2): the same function on the same arguments, so
the same floats (docs/design.md, "The compiled kernel").

numba is imported by `load_numba` only (core.sim.batch calls it): until then `jitable`
and `specialise` record what they mark, so a Python path (simulate, the nodes, the
tools) never imports it.
"""

from collections import namedtuple
from dataclasses import fields, is_dataclass
import inspect
import math

from .params import drag_speed, Plant, Scenario, SECTIONS

_MARKED = []  # (function, register_jitable options) marked before load_numba
_SPECIALISED = []  # specialise's (fn, on, off, section) before load_numba
_LOADED = []  # [True] once load_numba has registered everything


def jitable(fn=None, **options):
    """
    Mark fn for compiled code (numba's register_jitable, with its options); return fn.

    fn itself is unchanged: called from Python it is the source as written. Compiled,
    any numba kernel that calls it compiles it in; inline='always' inlines it at numba
    IR level. Registered with numba by `load_numba` (at once when it has run).
    """
    if fn is None:
        return lambda f: jitable(f, **options)
    if _LOADED:
        _register(fn, options)
    else:
        _MARKED.append((fn, options))
    return fn


def _register(fn, options: dict):
    """Call numba's register_jitable on fn (with options, as @register_jitable(...))."""
    from numba.extending import register_jitable
    if options:
        register_jitable(**options)(fn)
    else:
        register_jitable(fn)


jitable(drag_speed)  # (params cannot import this module, which reads params)


def _choice_codes():
    """Return {choice string: its index in its field's choices} over all sections."""
    codes = {}
    for cls in SECTIONS.values():
        for f in fields(cls):
            for i, c in enumerate(f.metadata.get('choices') or ()):
                if codes.setdefault(c, i) != i:  # pragma: no cover (caught by the tests)
                    raise RuntimeError(f'choice {c!r} has two codes')
    return codes


# String parameters reach compiled code as these integer codes (docs/design.md).
CODES = _choice_codes()


def is_choice(value, literal: str) -> bool:
    """Return whether a choice parameter (string, or its code in compiled code) is literal."""
    return value == literal


def is_enabled(section) -> bool:
    """Return section.enabled; in compiled code a constant of the section's type (_ON)."""
    return section.enabled


def specialise(fn, on, off, section: str):
    """
    Make compiled calls of fn(..., s, ...) calls of on or off, as s.<section> is enabled.

    fn is the Python dispatch (`on(...) if is_enabled(s.section) else off(...)`), with
    the arguments of on and off, one of them the scenario s. Compiled, the section's
    type carries the flag (as_tuple), so only the chosen one is typed, compiled and
    inlined: the kernel of the other value has none of its code. Returns fn.
    """
    if _LOADED:
        _overload_pick(fn, on, off, section)
    else:
        _SPECIALISED.append((fn, on, off, section))
    return fn


def _overload_pick(fn, on, off, section: str):
    """Register the compiled fn of `specialise`: on or off, by the section's type."""
    from numba.extending import overload
    k = list(inspect.signature(fn).parameters).index('s')

    def pick(*args):
        st = args[k]
        flag = _flag_of(st.types[st.fields.index(section)])
        return None if flag is None else (on if flag else off)
    pick.__signature__ = inspect.signature(fn)  # numba checks it against on's and off's
    overload(fn, inline='always')(pick)


def buffer(n: int):
    """Return a work vector of n zeros: a list in Python (fast to index), an array compiled."""
    return [0.0] * n


def load_numba() -> bool:
    """
    Import numba and register everything marked for compiled code; return True (once).

    The jitable functions, the specialised ones, and the compiled versions of `buffer`,
    `is_choice`, `is_enabled` and of math.hypot (`_hypot_pure`). Raises ImportError when
    numba is not installed (it is needed for the batch simulator only).
    """
    if _LOADED:
        return True
    _register_compiled()
    _LOADED.append(True)
    for fn, options in _MARKED:
        _register(fn, options)
    for args in _SPECIALISED:
        _overload_pick(*args)
    _MARKED.clear()
    _SPECIALISED.clear()
    return True


def _register_compiled():
    """Register the compiled versions of buffer, is_choice, is_enabled and math.hypot."""
    from numba import types
    from numba.core import cgutils
    from numba.core.errors import TypingError
    from numba.core.imputils import lower_builtin
    from numba.extending import overload
    import numpy as np

    @overload(buffer)
    def _buffer_compiled(n):
        return lambda n: np.zeros(n)

    @lower_builtin(math.hypot, types.float64, types.float64)
    def _hypot_pure(context, builder, sig, args):
        # more specific than numba's (types.Float, types.Float), so it is the one used;
        # the call is the same libm function on the same arguments (module docstring)
        d = context.get_value_type(types.float64)
        fn = cgutils.get_or_insert_function(builder.module, cgutils.ir.FunctionType(d, (d, d)),
                                            'hypot')
        fn.attributes.add('readnone')
        fn.attributes.add('nounwind')
        for name in ('speculatable', 'willreturn'):  # (llvmlite's list of names lacks
            set.add(fn.attributes, name)            # them; LLVM's IR has them)
        return builder.call(fn, args)

    @overload(is_choice)
    def _is_choice_compiled(value, literal):
        # Compare a choice code with the code of a string literal, resolved at compile time.
        if isinstance(value, types.Integer):
            if not isinstance(literal, types.StringLiteral):
                raise TypingError('is_choice: the choice must be a string literal')
            code = CODES[literal.literal_value]
            return lambda value, literal: value == code
        return lambda value, literal: value == literal

    @overload(is_enabled, inline='always')
    def _is_enabled_compiled(section):
        # The flag is in the type (as_tuple): a constant, so the other branch is dropped.
        flag = _flag_of(section)
        if flag is None:
            return lambda section: section.enabled
        return (lambda section: True) if flag else (lambda section: False)


def _flag_of(section_type):
    """Return the flag (True, False) a section's numba type carries, None if it has none."""
    cls = getattr(section_type, 'instance_class', None)
    return True if cls in _ON.values() else (False if cls in _OFF else None)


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
PlantT = _tuple_type(Plant)
ScenarioT = _tuple_type(Scenario)
# Sections whose enabled flag is in their type (`is_enabled`, `as_tuple`): enabled, off.
EstimatorOnT = namedtuple('EstimatorOnT', EstimatorT._fields)
_ON = {'Estimator': EstimatorOnT}
_TYPES = {'Vehicle': VehicleT, 'Actuation': ActuationT, 'Station': StationT,
          'Stage1': Stage1T, 'Stage2': Stage2T, 'Supervisor': SupervisorT,
          'Initial': InitialT, 'Noise': NoiseT, 'Current': CurrentT, 'Sim': SimT,
          'Approach': ApproachT, 'Usbl': UsblT, 'Safety': SafetyT, 'Estimator': EstimatorT,
          'Plant': PlantT, 'Scenario': ScenarioT}
_OFF = (EstimatorT,)


def as_tuple(obj):
    """Return a parameter dataclass (or a whole Scenario) as nested NamedTuples."""
    if not is_dataclass(obj):
        return obj
    name = type(obj).__name__
    cls = _ON[name] if name in _ON and obj.enabled else _TYPES[name]
    vals = []
    for f in fields(obj):
        v = getattr(obj, f.name)
        if f.metadata.get('compiled') is False:
            v = 0  # (Scenario.truth: its values reach compiled code resolved, as plant)
        elif f.metadata.get('choices'):
            v = CODES[v]
        elif isinstance(v, str):
            v = 0  # free text (a frame id) is never read by compiled code; text slows it
        vals.append(as_tuple(v))
    return cls(*vals)
