"""
The nodes' console scripts: `--help` is answered before the node module is imported.

A node module imports rclpy, the message packages and (through the core) numba, which
takes seconds on a loaded machine; the help needs none of it. The docstring is read
from the module's source, the rest from nodes/interfaces.py. Without --help the node's
own main() runs (which answers --help too, for `python -m auv_docking.nodes.<name>`).
"""

import ast
import importlib
import importlib.util
from pathlib import Path
import sys


def node_doc(name: str) -> str:
    """Return the docstring of auv_docking.nodes.<name> without importing it."""
    spec = importlib.util.find_spec(f'{__package__}.{name}')
    return ast.get_docstring(ast.parse(Path(spec.origin).read_text())) or ''


def run_or_help(name: str, run, args=None):
    """Print the --help of node name if asked (return 0), else return run()."""
    from .help import help_text, wants_help
    if wants_help(sys.argv[1:] if args is None else args):
        from .interfaces import NODES
        sys.stdout.write(help_text(NODES[name], name, node_doc(name)))
        return 0
    return run()


def _entry(name: str):
    def main(args=None):
        return run_or_help(name, lambda: importlib.import_module(
            f'{__package__}.{name}').main(args), args)
    main.__name__ = name
    main.__doc__ = f'Run {name} (or print its --help).'
    return main


docking_controller = _entry('docking_controller')
plant_simulator = _entry('plant_simulator')
usbl_simulator = _entry('usbl_simulator')
usbl_driver = _entry('usbl_driver')
