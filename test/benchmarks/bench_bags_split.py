"""
Benchmark: reading a split bag (5 files) against the same bag in one file, same run.

    PYTHONPATH=. python test/benchmarks/bench_bags_split.py [--messages 1000000] [--quick]
                                                             [--repeat 5] [--json]

Writes MESSAGES messages (usbl/left, usbl/right, nav/twist, cmd/wrench of a 1 kHz
closed loop's shape, packed by ros.cdr) with our BagWriter into one file and into five
(max_file_bytes = a fifth of the one file), for mcap and sqlite3. Then, in this one
process, the two layouts are read alternately --repeat times each: every message raw
(Bag.messages) and the evaluation inputs (evaluate.load_inputs: numpy batches on mcap,
row by row on sqlite3). The figure is the ratio of the CPU time (this process's user +
system; what the read costs whatever the machine's load) of the split bag to the one
file, minimum over the repeats; the wall-time ratio is in the detail. Target: at most
1.1x. --quick: 200,000 messages, 2 repeats. --json: the last line is one JSON object
for test/benchmarks/report.py.
"""

import argparse
import gc
import json
import math
from pathlib import Path
import shutil
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parent.parent.parent
sys.path[:0] = [str(ROOT)]

from auv_docking.bags.evaluate import load_inputs  # noqa: E402
from auv_docking.bags.storage import Bag  # noqa: E402
from auv_docking.bags.writer import BagWriter  # noqa: E402
from auv_docking.ros import cdr  # noqa: E402
from auv_docking.ros.topics import type_of  # noqa: E402

TARGET = 1.1  # split / one file, at most
TOPICS = {'usbl/left': cdr.POINT_STAMPED, 'usbl/right': cdr.POINT_STAMPED,
          'nav/twist': cdr.TWIST_STAMPED, 'cmd/wrench': cdr.WRENCH_STAMPED}


def write(path, storage: str, n: int, split_bytes: int = 0) -> int:
    """Write n messages (4 a 1 ms step) to a new bag; return the bytes it split on."""
    w = BagWriter(path, storage, flush_s=3600.0, max_file_bytes=split_bytes)
    ids = {t: w.add_connection(t, type_of(t)) for t in TOPICS}
    packs = [(ids[t], layout.template('base_link').pack, layout.values.size // 8)
             for t, layout in TOPICS.items()]
    for k in range(n // 4):
        t_ns = k * 1_000_000
        x = math.sin(k * 1e-3)
        for cid, pack, width in packs:
            w.write(cid, t_ns, pack(t_ns, *([x] * width)))
    counted = w._bytes  # what max_file_bytes is compared with, for a split into five
    w.close()
    return counted


def _raw(bag) -> int:
    with Bag(bag) as b:
        return sum(1 for _ in b.messages())


def _inputs(bag) -> int:
    return load_inputs(bag).n_messages


def _timed(fn, bag):
    gc.collect()  # each read starts from the same heap, not the previous read's garbage
    c0, w0 = time.process_time(), time.perf_counter()
    n = fn(bag)
    return time.process_time() - c0, time.perf_counter() - w0, n


def measure(bags: dict, repeat: int) -> dict:
    """Return {(storage, read): {'one'|'split': [(cpu, wall)]}}, the layouts alternating."""
    out = {}
    for rep in range(repeat):
        for storage in ('mcap', 'sqlite3'):
            for read, fn in (('raw', _raw), ('inputs', _inputs)):
                for layout in ('one', 'split') if rep % 2 == 0 else ('split', 'one'):
                    cpu, wall, n = _timed(fn, bags[storage, layout])
                    out.setdefault((storage, read), {}).setdefault(layout, []).append(
                        (cpu, wall, n))
    return out


def rows(res: dict, n_files: dict) -> list:
    """Return report.py rows: CPU ratio split / one file, minimum over the repeats."""
    out = []
    for (storage, read), by in res.items():
        one, split = min(by['one']), min(by['split'])
        assert one[2] == split[2], (storage, read, one, split)  # the same messages read
        ratio = split[0] / one[0]
        wall = min(w for _, w, _ in by['split']) / min(w for _, w, _ in by['one'])
        what = 'every message raw' if read == 'raw' else 'evaluation inputs'
        out.append({
            'key': f'bags.split.{storage}.{read}', 'value': round(ratio, 3), 'unit': 'x',
            'label': f'split bag ({n_files[storage]} files) read, {what}, {storage}',
            'baseline': 1.0, 'baseline_label': 'the same bag in one file, same run',
            'better': 'lower', 'target': f'<= {TARGET}x', 'met': ratio <= TARGET,
            'detail': f'{one[2]} messages; CPU {split[0]:.2f} s vs {one[0]:.2f} s (min of '
                      f'{len(by["one"])}); wall ratio {wall:.3f}'})
    return out


def main():
    """Write the bags, read them alternately, print the ratios."""
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--messages', type=int, default=None)
    p.add_argument('--repeat', type=int, default=None)
    p.add_argument('--quick', action='store_true', help='200,000 messages, 2 repeats')
    p.add_argument('--json', action='store_true', help='print one JSON object last')
    args = p.parse_args()
    n = args.messages or (200_000 if args.quick else 1_000_000)
    repeat = args.repeat or (2 if args.quick else 5)
    tmp = Path(tempfile.mkdtemp(prefix='bench_bags_split_'))
    try:
        bags, n_files = {}, {}
        for storage in ('mcap', 'sqlite3'):
            t0 = time.perf_counter()
            one, split = tmp / f'{storage}-one', tmp / f'{storage}-split'
            write(split, storage, n, write(one, storage, n) // 5 + 1)
            size = sum(f.stat().st_size for f in one.iterdir())
            bags[storage, 'one'], bags[storage, 'split'] = one, split
            with Bag(split) as b:
                n_files[storage] = len(b.files)
            print(f'{storage}: {n} messages, {size / 1e6:.0f} MB, {n_files[storage]} files '
                  f'when split, written in {time.perf_counter() - t0:.0f} s', flush=True)
        out = rows(measure(bags, repeat), n_files)
        for r in out:
            print(f'{r["label"]:58s} {r["value"]:.3f}x ({r["detail"]})', flush=True)
        if args.json:
            print(json.dumps({'rows': out}))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == '__main__':
    main()
