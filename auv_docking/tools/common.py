"""Shared command-line plumbing: scenario options, errors as one line, JSON output."""

import argparse
from contextlib import contextmanager
import json
import math
import os
import sys

from ..config import load_scenario
from ..core.params import ParameterError
from ..interrupt import install, Interrupted, raise_on_signals, restore


CONFIG_HELP = ('scenario parameter file, a path or a packaged name (e.g. vehicles/NAME.yaml); '
               'repeatable: the files are layers, a later one winning key by key, as several '
               '--params-file in ROS')


def add_scenario_args(p: argparse.ArgumentParser):
    """Add --config (repeatable: layers) and --set to a parser."""
    p.add_argument('--config', action='append', metavar='FILE',
                   help=CONFIG_HELP + ' (default: paper.yaml)')
    add_set_arg(p)


def add_set_arg(p: argparse.ArgumentParser, example: str = 'stage1.V_d=1.0'):
    """Add --set SECTION.KEY=VALUE (repeatable) to a parser."""
    p.add_argument('--set', action='append', default=[], metavar='SECTION.KEY=VALUE',
                   help=f'override one parameter (repeatable, after every --config), '
                        f'e.g. --set {example}')


def scenario_from_args(args):
    """Return the Scenario the parsed arguments describe (paper.yaml without --config)."""
    return load_scenario(args.config or ['paper.yaml'], args.set)


def fail(msg: str, code: int = 2):
    """Print a one-line error and exit with code."""
    print(f'error: {msg}', file=sys.stderr)
    raise SystemExit(code)


def run_cli(main_fn):
    """
    Call main_fn(), turning expected errors into one-line messages.

    SIGINT and SIGTERM raise Interrupted from the start (whatever the parent left them
    as): one line `error: interrupted`, exit 130 or 143.
    """
    old = {}
    try:
        old = raise_on_signals()
        code = main_fn()
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return code
    except BrokenPipeError:
        # `docking_sim | head -3`: the reader is gone, which is no error of ours. Point
        # stdout at /dev/null so the interpreter's final flush does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (ParameterError, FileNotFoundError, ValueError) as e:
        fail(str(e))
    except Interrupted as e:
        fail('interrupted', e.exit_code)
    except KeyboardInterrupt:
        fail('interrupted', 130)
    finally:
        restore(old)


@contextmanager
def tool_node(name: str, domain_id, stop, **node_kwargs):
    """
    Yield (context, node): node `name` in an rclpy Context of its own on domain_id.

    Meanwhile SIGINT and SIGTERM set the threading.Event stop (rclpy installs no
    handler). The node has no parameter services and no /rosout; node_kwargs go to
    rclpy's Node. On exit the node is destroyed, the context shut down and the signal
    handlers restored.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    old = install(lambda *_: stop.set())
    ctx = Context()
    rclpy.init(args=[], context=ctx, domain_id=domain_id,
               signal_handler_options=rclpy.SignalHandlerOptions.NO)
    node = None
    try:
        node = Node(name, context=ctx, start_parameter_services=False, enable_rosout=False,
                    **node_kwargs)
        yield ctx, node
    finally:
        if node is not None:
            node.destroy_node()
        ctx.try_shutdown()
        restore(old)


def _clean(o):
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    return o


def print_json(obj):
    """Print obj as one JSON object on stdout (non-finite numbers become null)."""
    print(json.dumps(_clean(obj)))
