"""
Scenario files: find them in any install, load them, apply `--set` overrides.

A scenario file is a ROS 2 parameter file. The scenario lives under the `/**`
wildcard so every node gets it:

    /**:
      ros__parameters:
        stage1:
          V_d: 1.6438

Blocks for named nodes hold node-only parameters and are ignored offline.
"""

from dataclasses import asdict
import os
from pathlib import Path
import re
import sys

import yaml

from .core.params import (ParameterError, Scenario, scenario_from_flat, scenario_from_nested,
                          SECTIONS)

PACKAGE = 'auv_docking'
_FLOAT = re.compile(r'[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+')  # exponent, no dot: 1e-6


def config_dirs():
    """Yield the folders that may hold the packaged config files, best first."""
    src = Path(__file__).resolve().parent.parent / 'config'  # source tree / pip -e
    if src.is_dir():
        yield src
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            yield Path(prefix) / 'share' / PACKAGE / 'config'
    yield Path(sys.prefix) / 'share' / PACKAGE / 'config'  # pip install .


MAX_FILE_BYTES = 1_000_000  # parameter files larger than this are refused unparsed


def find_config(name: str) -> Path:
    """
    Return the path of a config given as a path or as a packaged file name.

    A bare name ('paper.yaml') is looked for in the current folder, then among the
    packaged configs; a name with a folder part ('/no/such/anywhere.yaml', './x.yaml')
    is that file only, never swapped for a packaged one of the same name.
    """
    p = Path(name)
    if p.is_file():
        return p
    if p.name != name or not p.name:
        raise FileNotFoundError(f'config {name!r}: no such file')
    for d in config_dirs():
        cand = d / p.name
        if cand.is_file():
            return cand
    raise FileNotFoundError(f'config {name!r} not found (looked in the current folder and '
                            f'{", ".join(str(d) for d in config_dirs())})')


def check_file_size(path, what: str = 'parameter file'):
    """Raise ParameterError if the file is larger than MAX_FILE_BYTES (before parsing it)."""
    try:
        size = Path(path).stat().st_size
    except OSError as e:
        raise ParameterError(f'{path}: cannot read the {what}: {e.strerror}') from None
    if size > MAX_FILE_BYTES:
        raise ParameterError(f'{path}: {size} bytes, larger than the {MAX_FILE_BYTES} bytes '
                             f'a {what} may have (refused unparsed)')


def read_parameter_file(path) -> dict:
    """Return the nested `/**` ros__parameters of a parameter file (an error if none)."""
    check_file_size(path)
    try:
        data = yaml.safe_load(Path(path).read_text())
    except yaml.YAMLError as e:
        raise ParameterError(f'{path}: not valid YAML: {e}') from None
    except (OSError, UnicodeDecodeError) as e:
        raise ParameterError(f'{path}: cannot read it: {e}') from None
    if data is not None and not isinstance(data, dict):
        raise ParameterError(f'{path}: expected a ROS 2 parameter file (node: ros__parameters)')
    block = (data or {}).get('/**', {})
    if not isinstance(block, dict) or (block and 'ros__parameters' not in block):
        raise ParameterError(f'{path}: "/**" must hold a ros__parameters mapping')
    params = block.get('ros__parameters', {}) if block else {}
    if not isinstance(params, dict) or not params:
        others = ', '.join(str(k) for k in (data or {}) if k != '/**')
        raise ParameterError(f'{path}: no scenario in it (no "/**": ros__parameters block'
                             + (f'; only {others}' if others else '') + ')')
    return params


def parse_overrides(items) -> dict:
    """Return {'section.key': value} from `section.key=value` strings (YAML values)."""
    out = {}
    for item in items or ():
        key, sep, text = item.partition('=')
        if not sep or '.' not in key:
            raise ParameterError(f'--set {item!r}: expected section.key=value')
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ParameterError(f'--set {item!r}: value is not valid YAML') from None
        if isinstance(value, str) and _FLOAT.fullmatch(value.strip()):
            value = float(value)  # YAML 1.1 reads 1e-6 (no dot) as a string
        out[key.strip()] = value
    return out


def load_scenario(name: str | None = 'paper.yaml', overrides=()) -> Scenario:
    """Return the validated Scenario of a config file plus `--set` overrides."""
    tree = read_parameter_file(find_config(name)) if name else {}
    s = scenario_from_nested(tree)
    return scenario_from_flat(parse_overrides(overrides), base=s) if overrides else s


def scenario_tree(s: Scenario) -> dict:
    """Return the nested {section: {key: value}} of a Scenario (tuples as lists)."""
    tree = {name: asdict(getattr(s, name)) for name in SECTIONS}
    for sec in tree.values():
        for k, v in sec.items():
            if isinstance(v, tuple):
                sec[k] = list(v)
    return tree


def scenario_yaml(s: Scenario) -> str:
    """Return a Scenario as a ROS 2 parameter file text (what a bag stores)."""
    return yaml.safe_dump({'/**': {'ros__parameters': scenario_tree(s)}}, sort_keys=False)


def _stored_before_continuous(tree):
    """
    Return a stored scenario tree, the sim section of bags recorded before 2026-12 renewed.

    Those have sim.log_rate_hz (never read, dropped) and sim.control_rate_hz = 0 for the
    offline continuous loop, which the nodes ran at 100 Hz: now sim.continuous.
    """
    sim = tree.get('sim') if isinstance(tree, dict) else None
    if isinstance(sim, dict) and 'continuous' not in sim and 'log_rate_hz' in sim:
        sim = {k: v for k, v in sim.items() if k != 'log_rate_hz'}
        rate = sim.get('control_rate_hz', 0.0)
        if isinstance(rate, (int, float)) and rate <= 0.0:
            sim.update(continuous=True, control_rate_hz=100.0)
        else:
            sim['continuous'] = False
        tree = {**tree, 'sim': sim}
    return tree


def scenario_from_yaml(text: str, overrides=()) -> Scenario:
    """Return the Scenario of a parameter file text plus `--set` overrides."""
    try:
        data = yaml.safe_load(text) or {}
        tree = data['/**']['ros__parameters']
    except (yaml.YAMLError, KeyError, TypeError):
        raise ParameterError('stored scenario is not a ROS 2 parameter file') from None
    s = scenario_from_nested(_stored_before_continuous(tree))
    return scenario_from_flat(parse_overrides(overrides), base=s) if overrides else s
