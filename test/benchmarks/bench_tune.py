"""
docking_tune's targets: the tuned layers validated, SIRENE against the paper, the tune's time.

    nice -n 10 .venv/bin/python test/benchmarks/bench_tune.py [--quick] [--json]
        [--profile NAME=PROFILE:TUNED ...] [--time-tune PROFILE|none] [--workers 2]

For each profile with a tuned layer (default: the shipped config/gains/NAME.yaml): one
campaign of --runs (1000; --quick 160) runs, anywhere starts on the 60-150 m ring over
`currents.yaml`'s noise and estimator, currents of half the authority limit from 16
directions, a plant truth per run of +-20 % masses and inertia and +-30 % damping
(core/tune/objective.py, at seed VALIDATION_SEED, which no tuning used): docked
fraction (target >= 99 %), runs between the transponders (target 0), docked final
|l_y| p95 (target <= 0.3 m). On SIRENE the same campaign with the paper's gains
(paper_gains.yaml: the paper's Section 4 values) is the baseline the tuned gains must
reach. --time-tune PROFILE (default sirene) times `docking_tune` on it with its default
budget (--quick: a small one), and runs a small budget in this process and on --cluster
local:2 to check the same seed finds the same gains. Prints CPU time beside wall (the
machine is shared). Needs `pip install .` of the tree (the packaged configs).
"""

import argparse
import json
from pathlib import Path
import resource
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
VALIDATION_SEED = 101  # not 0 + 1, the validation of a default docking_tune
BASE = 'currents.yaml'
SHIPPED = ('sirene', 'bluerov2_heavy', 'girona500')  # config/gains/NAME.yaml
MODEL_ERROR = (20.0, 30.0)  # [%] masses and inertia, damping (docking_tune's default)


def _cpu() -> float:
    r, c = (resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    return r.ru_utime + r.ru_stime + c.ru_utime + c.ru_stime


def validate(layers, runs: int, workers: int) -> dict:
    """Return the validation score of a scenario's layers, with wall and CPU time."""
    from auv_docking.config import load_scenario
    from auv_docking.core.sim.campaign import in_process, run_campaigns
    from auv_docking.core.tune.objective import campaign_specs, model_error, score
    s = load_scenario([str(x) for x in layers])
    specs = campaign_specs(s, runs, VALIDATION_SEED, (60.0, 150.0), 16, 0.5,
                           model_error(*MODEL_ERROR))
    w0, c0 = time.perf_counter(), _cpu()
    sc = score(run_campaigns(specs, max(8 * workers, 16), in_process(workers)), s.sim.t_max)
    sc.update(wall_s=time.perf_counter() - w0, cpu_s=_cpu() - c0)
    return sc


def at_least_as_good(sc: dict, base: dict) -> bool:
    """
    Return whether score sc is at least as good as base by the tune's objective.

    The docked fraction first (no more runs between the transponders), the |l_y| p95
    target met, the time to dock second.
    """
    return (sc['docked'] >= base['docked'] and sc['crossing_runs'] <= base['crossing_runs']
            and sc['l_y_p95'] is not None and sc['l_y_p95'] <= 0.3
            and sc['t_dock_median'] <= base['t_dock_median'])


def _rows_of(name: str, sc: dict, base: dict | None) -> list:
    detail = (f'{sc["runs"]} runs, 16 directions at 0.5 x the authority limit, seed '
              f'{VALIDATION_SEED}; {sc["wall_s"]:.0f} s wall, {sc["cpu_s"]:.0f} s CPU')
    frac = sc['docked'] / sc['runs']
    rows = [
        {'key': f'tune_{name}_docked', 'label': f'{name}: tuned layer, docked fraction',
         'value': frac, 'unit': '', 'better': 'higher', 'target': '>= 0.99',
         'met': frac >= 0.99, 'detail': detail,
         'baseline': None if base is None else base['docked'] / base['runs'],
         'baseline_label': None if base is None else "the paper's gains, same campaign"},
        {'key': f'tune_{name}_crossing', 'label': f'{name}: runs between the transponders',
         'value': float(sc['crossing_runs']), 'unit': 'runs', 'better': 'lower',
         'target': '0', 'met': sc['crossing_runs'] == 0, 'detail': detail,
         'baseline': None if base is None else float(base['crossing_runs']),
         'baseline_label': None if base is None else "the paper's gains"},
        {'key': f'tune_{name}_ly_p95', 'label': f'{name}: docked final |l_y| p95',
         'value': sc['l_y_p95'], 'unit': 'm', 'better': 'lower', 'target': '<= 0.3',
         'met': sc['l_y_p95'] is not None and sc['l_y_p95'] <= 0.3, 'detail': detail,
         'baseline': None if base is None else base['l_y_p95'],
         'baseline_label': None if base is None else "the paper's gains"},
    ]
    t, t0 = sc['t_dock_median'], None if base is None else base['t_dock_median']
    rows.append({'key': f'tune_{name}_t_dock', 'label': f'{name}: docked t_dock median',
                 'value': t, 'unit': 's', 'better': 'lower', 'target': None, 'met': None,
                 'detail': detail, 'baseline': t0,
                 'baseline_label': None if base is None else "the paper's gains"})
    if base is not None:
        ok = at_least_as_good(sc, base)
        rows.append({'key': f'tune_{name}_vs_paper', 'label': f'{name}: tuned at least as '
                     "good as the paper's gains", 'value': float(ok), 'unit': '',
                     'better': 'higher', 'baseline': None, 'baseline_label': None,
                     'target': '1: docked >=, crossings <=, p95 <= 0.3 m, t_dock median '
                               "<= the paper's", 'met': ok, 'detail': detail})
    return rows


QUICK_BUDGET = ['--trials', '6', '--runs', '32', '--validate-runs', '64', '--select', '2']


def _docking_tune(profile: str, out: str, extra) -> tuple:
    """Run docking_tune (this venv, nice as the caller); return (report, wall [s])."""
    cmd = [sys.executable, '-m', 'auv_docking.tools.tune', '--vehicle', profile, '-o', out,
           '--json', *extra]
    w0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if p.returncode:
        raise SystemExit(f'docking_tune failed: {p.stderr.strip()[-300:]}')
    return json.loads(p.stdout.strip().splitlines()[-1]), time.perf_counter() - w0


def _budget(rep: dict) -> str:
    return (f'{rep["trials"]} trials x {rep["runs_per_trial"]} runs + '
            f'{len(rep["selection"])} x {rep["validation_runs"]} validation runs')


def time_tune(profile: str, quick: bool) -> list:
    """
    Return the rows of docking_tune on profile: its time, and the same gains on a cluster.

    The time is of the default budget (QUICK_BUDGET with --quick); whether --cluster
    local:2 finds the same gains as this process with the same seed is always on
    QUICK_BUDGET (a second full tune would double the benchmark).
    """
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        small, w_small = _docking_tune(profile, f'{tmp}/a.yaml', QUICK_BUDGET)
        other, w_other = _docking_tune(profile, f'{tmp}/b.yaml',
                                       QUICK_BUDGET + ['--cluster', 'local:2'])
        full, w_full = (small, w_small) if quick else \
            _docking_tune(profile, f'{tmp}/c.yaml', [])
    rows.append({'key': 'tune_time', 'label': f'docking_tune {Path(profile).stem}, '
                 'in process', 'value': w_full, 'unit': 's', 'better': 'lower',
                 'baseline': None, 'baseline_label': None, 'target': '<= 1800 s',
                 'met': w_full <= 1800.0 if not quick else None,
                 'detail': f'{_budget(full)}; {full["cpu_time_s"]:.0f} s CPU'})
    rows.append({'key': 'tune_cluster_same_gains', 'label': f'docking_tune '
                 f'{Path(profile).stem}: --cluster local:2 finds the same gains',
                 'value': float(small['best']['params'] == other['best']['params']),
                 'unit': '', 'better': 'higher', 'baseline': None, 'baseline_label': None,
                 'target': '1 (the same gains)',
                 'met': small['best']['params'] == other['best']['params'],
                 'detail': f'{_budget(small)}, seed 0; the same trial history: '
                           f'{small["history"] == other["history"]}; {w_small:.0f} s '
                           f'in process, {w_other:.0f} s on local:2 (wall)'})
    return rows


def _profile(text: str):
    name, _, rest = text.partition('=')
    profile, _, tuned = rest.partition(':')
    if not (name and profile and tuned):
        raise argparse.ArgumentTypeError(f'{text!r}: expected NAME=PROFILE:TUNED')
    return name, profile, tuned


def main(argv=None):
    """Run the benchmark; print the rows (and one JSON object last with --json)."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--quick', action='store_true', help='160 runs a campaign')
    p.add_argument('--json', action='store_true')
    p.add_argument('--runs', type=int, default=0)
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--profile', type=_profile, action='append', default=[],
                   help='NAME=PROFILE:TUNED (a profile and its tuned layer; default the '
                        'shipped ones, vehicles/NAME.yaml:gains/NAME.yaml)')
    p.add_argument('--paper', metavar='NAME', default='sirene',
                   help="the profile that also runs the paper's gains (default sirene)")
    p.add_argument('--time-tune', metavar='PROFILE', default='sirene',
                   help="the profile docking_tune is timed on (default sirene; 'none': "
                        'not timed)')
    args = p.parse_args(argv)
    args.profile = args.profile or [(n, f'vehicles/{n}.yaml', f'gains/{n}.yaml')
                                    for n in SHIPPED]
    runs = args.runs or (160 if args.quick else 1000)
    rows = []
    paper_gains = ROOT / 'test' / 'benchmarks' / 'paper_gains.yaml'
    for name, profile, tuned in args.profile:
        base = (validate([BASE, profile, paper_gains], runs, args.workers)
                if name == args.paper else None)
        sc = validate([BASE, profile, tuned], runs, args.workers)
        rows += _rows_of(name, sc, base)
    if args.time_tune != 'none':
        rows += time_tune(args.time_tune, args.quick)
    for r in rows:
        print(f'{r["label"]:60s} {r["value"]!s:>10} {r["unit"]:5s} target {r["target"]}: '
              f'{ {True: "met", False: "NOT met", None: "-"}[r["met"]]} ({r["detail"]})',
              file=sys.stderr)
    if args.json:
        print(json.dumps({'rows': rows}))


if __name__ == '__main__':
    main()
