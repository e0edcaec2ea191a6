"""
docking_bag_repair: rewrite a damaged bag as a complete rosbag2 bag with metadata.yaml.

Reads every message that can still be read (a killed recording up to its last complete
chunk or commit; a chunk that fails its CRC or its index is dropped, a CRC-less chunk
keeps the messages its index vouches for) and writes them, with the topics' types,
QoS and custom data, to a new bag (same storage; -o OUT, default BAG_repaired). Prints
the recovered messages per topic, one line each, then what was lost, and exits 0; a bag
with nothing to recover is an error (exit 2).
"""

import argparse
from pathlib import Path

from .common import run_cli


def build_parser():
    """Return the argument parser of docking_bag_repair."""
    p = argparse.ArgumentParser(prog='docking_bag_repair', description=__doc__)
    p.add_argument('bag', help='rosbag2 bag folder, or a .mcap/.db3 file')
    p.add_argument('-o', '--output', metavar='DIR',
                   help='new bag folder (default: BAG_repaired next to BAG)')
    p.add_argument('--storage', choices=('mcap', 'sqlite3'),
                   help='storage of the new bag (default: that of BAG)')
    return p


def repair(src, dst, storage=None) -> dict:
    """Copy what can be read of bag src into a new complete bag dst; return the summary."""
    from ..bags.storage import Bag, BagWriter
    bag = Bag(src, repair=True)
    try:
        writer = BagWriter(dst, storage or bag.storage)
        try:
            for key, value in bag.custom.items():
                writer.set_custom_data(key, str(value))
            ids = {}
            for c, t, raw in bag.messages():
                cid = ids.get(c.id)
                if cid is None:
                    cid = ids[c.id] = writer.add_connection(c.topic, c.msgtype, c.qos)
                writer.write(cid, t, raw)
            for c in bag.connections:  # topics without messages stay in the bag
                if c.id not in ids:
                    ids[c.id] = writer.add_connection(c.topic, c.msgtype, c.qos)
        finally:
            writer.close()
        counts = {c.topic: bag.counts.get(c.id, 0) for c in bag.connections}
        return {'counts': counts, 'lost': dict(bag.lost), 'damage': bag.damage,
                'complete': not bag.damage}
    finally:
        bag.close()


def main(argv=None):
    """Entry point of docking_bag_repair."""
    def _main():
        from ..bags.storage import BagError
        args = build_parser().parse_args(argv)
        src = Path(args.bag)
        dst = Path(args.output) if args.output else \
            src.with_name(src.stem + '_repaired' if src.is_file() else src.name + '_repaired')
        if dst.exists():
            raise ValueError(f'{dst}: already exists (a bag is never overwritten)')
        try:
            out = repair(src, dst, args.storage)
        except BagError as e:
            raise ValueError(str(e)) from None
        total = sum(out['counts'].values())
        for topic, n in sorted(out['counts'].items()):
            lost = out['lost'].get(topic)
            print(f'{topic}: {n} messages' + (f' ({lost} lost)' if lost else ''))
        print(f'recovered {total} messages on {len(out["counts"])} topics to {dst}'
              + (f'; {out["damage"]}' if out['damage'] else '; the bag was not damaged'))
        if total == 0:
            raise ValueError(f'{src}: no message could be recovered'
                             + (f' ({out["damage"]})' if out['damage'] else ''))
        return 0
    return run_cli(_main)


if __name__ == '__main__':  # pragma: no cover
    raise SystemExit(main())
