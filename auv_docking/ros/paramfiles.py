"""
The parameter files a node is given: found in its arguments, checked before and after rcl.

rcl's YAML parser is slow on large files and ignores SIGINT meanwhile
(docs/robustness.md, Configs), so `run_node` refuses a file over 1 MB before
rclpy.init (config.check_file_size). Once the
node exists, every file must hold a block for it (`/**`, its name, or a wildcard that
matches it) with parameters in it: a file with only another node's block (for example
usbl_driver_example.yaml given to docking_controller), or an empty one, would
otherwise run the built-in scenario without a word. Several files are layers (rcl merges
them, a later one winning): `check_scenario_keys` names the file of a bad scenario key
before rcl merges them. Both read a file as the tools do (config.read_yaml_file), so
what the tools refuse (duplicate keys, which rcl takes silently, the last one winning;
anchors and aliases; non-string keys; deep nesting; integers beyond int64) is refused
here too, before rcl parses it.
"""

import re

from ..core.params import build_section, ParameterError


def params_files_of(argv) -> list:
    """Return the --params-file paths of a command line (inside --ros-args sections)."""
    files = []
    in_ros = False
    it = iter(argv)
    for a in it:
        if a == '--ros-args':
            in_ros = True
        elif a == '--':
            in_ros = False
        elif in_ros and a == '--params-file':
            nxt = next(it, None)
            if nxt is not None:
                files.append(nxt)
        elif in_ros and a.startswith('--params-file='):
            files.append(a.partition('=')[2])
    return files


def _pattern(key: str):
    """Return the regex of a parameter-file node key ('/**', 'name', '/ns/*', ...)."""
    k = key if key.startswith('/') else '/' + key
    out = ''
    i = 0
    while i < len(k):
        if k.startswith('/**', i):
            out += '(/[^/]+)*'
            i += 3
        elif k[i] == '*':
            out += '[^/]*'
            i += 1
        else:
            out += re.escape(k[i])
            i += 1
    return re.compile(out)


def blocks_for(data, fqn: str) -> list:
    """Return the keys of the blocks of a parameter-file mapping that apply to node fqn."""
    if not isinstance(data, dict):
        return []
    keys = []
    for key, block in data.items():
        if isinstance(key, str) and _pattern(key).fullmatch(fqn) and isinstance(block, dict):
            params = block.get('ros__parameters')
            if isinstance(params, dict) and params:
                keys.append(key)
    return keys


def check_node_blocks(files, fqn: str):
    """Raise ParameterError naming a file that holds no parameters for node fqn."""
    from ..config import read_yaml_file
    for f in files:
        data = read_yaml_file(f, 'params file')
        if not blocks_for(data, fqn):
            others = [str(k) for k in data] if isinstance(data, dict) else []
            raise ParameterError(
                f'{f}: no parameters for node {fqn} in it (no "/**" or {fqn.lstrip("/")} '
                f'ros__parameters block' + (f'; only {", ".join(others)}' if others else '')
                + ')')


OUR_NODES = ('docking_controller', 'plant_simulator', 'usbl_simulator', 'usbl_driver')


def check_scenario_keys(files):
    """
    Raise ParameterError naming the file and key of a bad scenario value in a params file.

    In the `/**` block and the blocks of this package's nodes every mapping is a scenario
    section, each key validated as the offline tools do (core.params.build_section); the
    node-only options (plain values) are left to the node, which checks them after rcl
    has merged the files. Blocks of other nodes are not ours to judge.
    """
    from ..config import read_parameter_document
    for f in files:
        data = read_parameter_document(f)
        for key, block in data.items():
            if str(key).lstrip('/') not in OUR_NODES and key != '/**':
                continue
            params = block.get('ros__parameters') if isinstance(block, dict) else None
            for section, values in (params.items() if isinstance(params, dict) else ()):
                if not isinstance(values, dict):
                    continue
                try:
                    build_section(section, values)
                except ParameterError as e:
                    raise ParameterError(f'{f}: {e}') from None
