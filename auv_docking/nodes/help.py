"""
`<node> --help`: what a node does, its topics and services, its parameters.

Built from the node module's docstring, its entry in nodes/interfaces.py and the parameter
dataclasses' metadata (the same that make the ROS descriptors), so it cannot drift
from what the node declares. No rclpy here: help is printed without starting ROS.
"""

from dataclasses import fields
import math
from typing import NamedTuple

from ..core.params import flat_items, range_text, Scenario

KINDS = (('pub', 'publishes'), ('sub', 'subscribes'), ('srv', 'services'))


class Port(NamedTuple):
    """One topic or service of a node: kind 'pub', 'sub' or 'srv'."""

    kind: str
    name: str
    type: str  # noqa: A003 - the ROS interface type, as `ros2 interface show` names it
    meaning: str


def wants_help(argv) -> bool:
    """Tell whether -h/--help comes before any --ros-args (which ROS would parse)."""
    for a in argv:
        if a == '--ros-args':
            return False
        if a in ('-h', '--help'):
            return True
    return False


def _ros_type(default) -> str:
    if isinstance(default, bool):
        return 'bool'
    if isinstance(default, int):
        return 'integer'
    if isinstance(default, float):
        return 'double'
    if isinstance(default, tuple):
        return f'double[{len(default)}]'
    return 'string'


def _default_text(default) -> str:
    if isinstance(default, bool):
        return 'true' if default else 'false'
    if isinstance(default, tuple):
        return '[' + ', '.join(f'{x:g}' for x in default) + ']'
    if isinstance(default, str):
        return repr(default)
    return f'{default:g}' if isinstance(default, float) else str(default)


def _param_line(name: str, default, f) -> str:
    m = f.metadata
    unit = f' [{m["unit"]}]' if m.get('unit') else ''
    if m.get('choices'):
        allowed = 'one of ' + ', '.join(m['choices'])
    elif isinstance(default, (bool, str)):
        allowed = ''
    elif math.isfinite(m.get('lo', -math.inf)) or math.isfinite(m.get('hi', math.inf)):
        allowed = 'range ' + range_text(m)
    else:
        allowed = ''
    tail = f'; {allowed}' if allowed else ''
    return (f'  {name} ({_ros_type(default)}{unit}, default {_default_text(default)}{tail})\n'
            + _wrap(m.get('doc', '')))


def _wrap(text: str) -> str:
    import textwrap
    return textwrap.fill(text, 88, initial_indent=' ' * 6, subsequent_indent=' ' * 6,
                         break_on_hyphens=False)


def help_text(info, prog: str, doc: str) -> str:
    """Return the --help text of the node prog from its interfaces.NodeInfo and docstring."""
    out = [f'usage: {prog} [-h] [--ros-args [--params-file FILE] [-p NAME:=VALUE] ...]', '',
           (doc or '').strip(), '']
    ports = info.ports
    for kind, title in KINDS:
        chosen = [p for p in ports if p.kind == kind]
        if chosen:
            out.append(f'{title}:')
            out += [f'  {p.name}  ({p.type})\n' + _wrap(p.meaning) for p in chosen]
            out.append('')
    opts = info.options
    if opts is not None:
        out.append(f'node parameters (read-only; a params file block `{prog}:` or '
                   '-p NAME:=VALUE):')
        out += [_param_line(f.name, f.default, f) for f in fields(opts)]
        out.append('')
    out.append('scenario parameters it reads (read-only; a params file block `/**:`, as '
               'config/paper.yaml; the others there are checked, not declared):')
    for name, default, f in flat_items(Scenario()):
        if name in info.reads or name.partition('.')[0] in info.reads:
            out.append(_param_line(name, default, f))
    out += ['', 'A bad parameter is a one-line error and exit code 2. '
            'Ctrl-C or SIGTERM stops the node cleanly.']
    return '\n'.join(out) + '\n'
