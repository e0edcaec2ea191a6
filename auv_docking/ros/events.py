"""
What a node says in its log: the parameter source at start, and the docking events.

Pure (no rclpy): each function returns (level, line) pairs that the node hands to its
logger, which writes them to the console and /rosout. The controller calls
`state_events` only when docking/state changes (never per control step), so the
lockstep hot path logs nothing.
"""

INFO, WARN = 'info', 'warn'
WARN_STAGES = ('aborted', 'declined')  # a stage a user must look at


def params_files(*arg_lists) -> list:
    """Return the paths given to --params-file in ROS argument lists (in order, no repeats)."""
    out = []
    for args in arg_lists:
        args = list(args or ())
        for i, a in enumerate(args[:-1]):
            if a == '--params-file' and args[i + 1] not in out:
                out.append(args[i + 1])
    return out


def overrides_count(*arg_lists) -> int:
    """Return how many -p/--param NAME:=VALUE overrides the argument lists hold."""
    n = 0
    for args in arg_lists:
        args = list(args or ())
        n += sum(1 for i, a in enumerate(args[:-1]) if a in ('-p', '--param'))
    return n


def start_events(files, n_overrides: int, key_values: dict):
    """Return the start-up lines: where the parameters came from, and the key values."""
    values = ', '.join(f'{k} {v}' for k, v in key_values.items())
    if files:
        src = 'parameters from ' + ', '.join(files)
        if n_overrides:
            src += f' and {n_overrides} -p override{"s" if n_overrides > 1 else ""}'
        return [(INFO, f'{src}: {values}')]
    out = [(WARN, 'no params file given (--ros-args --params-file FILE): running the built-in '
                  'defaults' + (f' with {n_overrides} -p override'
                                f'{"s" if n_overrides > 1 else ""}' if n_overrides else ''))]
    return out + [(INFO, f'parameters: {values}')]


def _t(x) -> str:
    return '' if x is None or x == '' else f' at t = {float(x):.3f} s'


def state_events(prev, now):
    """
    Return the lines for a change of docking/state from prev to now.

    prev, now: (stage, faults, info) with stage the supervisor's stage name (the
    latched one during a fault), faults a tuple of fault names, info a dict with
    reason, t_start, t_switch, t_dock, t (the time of the change [s]). prev is None at
    start. A stage change is INFO (aborted and declined WARN), a fault entered WARN and
    a fault left INFO; docked says when.
    """
    stage, faults, info = now
    p_stage, p_faults = (None, ()) if prev is None else prev[:2]
    out = []
    if stage != p_stage:
        t = info.get('t')
        if stage == 'docked':
            out.append((INFO, f'docked{_t(info.get("t_dock") or t)}'))
        elif stage in WARN_STAGES:
            out.append((WARN, f'{stage}{_t(t)}: {info.get("reason", "")}'.rstrip(': ')))
        else:
            came = f'{p_stage} -> ' if p_stage is not None else ''
            reason = info.get('reason')
            out.append((INFO, f'stage {came}{stage}{_t(t)}' +
                        (f' ({reason})' if reason else '')))
    entered = [f for f in faults if f not in p_faults]
    left = [f for f in p_faults if f not in faults]
    if entered:
        out.append((WARN, f'fault entered: {", ".join(entered)} (stage {stage} latched, '
                          f'zero wrench){_t(info.get("t"))}'))
    if left:
        out.append((INFO, f'fault left: {", ".join(left)}{_t(info.get("t"))}'
                          + ('' if faults else ', commanding again')))
    return out
