"""
YAML of parameter files and `--set` values, read so that no text can hang or crash a tool.

`load(text, where)` is `yaml.safe_load` with what a ROS 2 parameter file may hold, and
one ParameterError line (naming `where` and the line) for the rest:

- a duplicate key (rcl takes the last one, silently): both lines named;
- an anchor or an alias (rcl refuses them: "Will not support aliasing"; an alias bomb
  also grows without bound once anything walks it);
- a key that is not a string (`1:`, `[a]:`, `true:`), and a merge key `<<`;
- nesting deeper than MAX_DEPTH (PyYAML's composer recurses, so deep enough nesting
  is a RecursionError);
- an integer outside int64 (ROS parameters are 64-bit; a huge one would overflow
  float()).

Every message shows a value through `core.params.shown`: at most about 80 characters,
and the whole repr of a huge or deeply shared value is never built.
"""

import yaml

from .core.params import ParameterError, shown

MAX_DEPTH = 32  # nesting levels; a parameter file needs about 5
INT64 = 2 ** 63


class _Refused(Exception):
    """Raised inside the loader; load() turns it into one ParameterError line."""

    def __init__(self, text: str, mark=None):
        super().__init__(text)
        self.line = None if mark is None else mark.line + 1


class SafeLoader(yaml.SafeLoader):
    """yaml.SafeLoader refusing what a parameter file must not hold (module docstring)."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        """Compose a node, refusing aliases, anchors and nesting deeper than MAX_DEPTH."""
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            raise _Refused(f'an alias (*{event.anchor}): aliases are not supported '
                           f'(nor by rcl)', event.start_mark)
        if getattr(event, 'anchor', None) is not None:
            raise _Refused(f'an anchor (&{event.anchor}): anchors are not supported '
                           f'(nor by rcl)', event.start_mark)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _Refused(f'nested deeper than {MAX_DEPTH} levels', event.start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        """Construct a mapping, refusing duplicate, merge and non-string keys."""
        if not isinstance(node, yaml.MappingNode):
            return super().construct_mapping(node, deep=deep)
        seen = {}
        for key_node, _ in node.value:
            if key_node.tag == 'tag:yaml.org,2002:merge':
                raise _Refused('a merge key (<<) is not supported', key_node.start_mark)
            key = self.construct_object(key_node, deep=True)
            if not isinstance(key, str):
                raise _Refused(f'key {shown(key)} is not a string (write it in quotes)',
                               key_node.start_mark)
            line = key_node.start_mark.line + 1
            if key in seen:
                raise _Refused(f'duplicate key {shown(key)} at lines {seen[key]} and {line}',
                               key_node.start_mark)
            seen[key] = line
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node):
        """Construct an integer, refusing one outside int64 (ROS parameters)."""
        text = self.construct_scalar(node)
        digits = text.lstrip('+-').replace('_', '')
        if len(digits) > 20 and digits.isdigit():  # int() of a huge decimal text is slow
            raise _Refused(f'integer of {len(digits)} digits is outside the 64-bit range',
                           node.start_mark)
        value = super().construct_yaml_int(node)
        if not -INT64 <= value < INT64:
            raise _Refused(f'integer {shown(value)} is outside the 64-bit range',
                           node.start_mark)
        return value


SafeLoader.add_constructor('tag:yaml.org,2002:int', SafeLoader.construct_yaml_int)


def load(text: str, where: str):
    """
    Return the YAML value of text, or raise ParameterError (one line naming where).

    where: the file (or '--set X') the text came from, first in the message.
    """
    try:
        return yaml.load(text, Loader=SafeLoader)  # noqa: S506 (SafeLoader's subclass)
    except _Refused as e:
        at = f' (line {e.line})' if e.line is not None and 'lines' not in str(e) else ''
        raise ParameterError(f'{where}: {e}{at}') from None
    except yaml.YAMLError as e:
        first = str(e).strip().splitlines()
        raise ParameterError(f'{where}: not valid YAML: '
                             f'{" ".join(ln.strip() for ln in first[:3])[:200]}') from None
    except RecursionError:  # pragma: no cover - MAX_DEPTH comes first
        raise ParameterError(f'{where}: nested too deep') from None
