"""Random objects against families only: ``make run``'s training once per share of random
training objects, each scored on the same held-out-family scenes and the same outside-shape
scenes (``torch_data/outside.py``), with GG-CNN's rule. One table, every % with its count.

    .venv/bin/python benchmarks/random_objects.py                       # 0, 0.2, 0.5: ~25 min on 2 cores
    .venv/bin/python benchmarks/random_objects.py --fractions 0 0.2 --steps 500
"""

import argparse
import json
import os

from torch_data.outside import OUTSIDE_SETS
from torch_data.train import main as train_main


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--fractions', type=float, nargs='+', default=[0.0, 0.2, 0.5])
    parser.add_argument('--steps', type=int, default=1500)
    parser.add_argument('--cache', type=int, default=1500, help='training images per run')
    parser.add_argument('--val-samples', type=int, default=200)
    parser.add_argument('--outside-scenes', type=int, default=500)
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--out', default='out/random_objects')
    args = parser.parse_args(argv)
    rows = []
    for fraction in args.fractions:
        out = os.path.join(args.out, f'random_{fraction:g}')
        summary = train_main(['--recipe', 'cpu', '--steps', str(args.steps), '--cache', str(args.cache),
                              '--eval-every', str(args.steps), '--val-samples', str(args.val_samples),
                              '--workers', str(args.workers), '--outside-scenes', str(args.outside_scenes),
                              '--random-fraction', str(fraction), '--no-progress', '--out', out])
        rows.append((fraction, summary))
    names = sorted(OUTSIDE_SETS)
    print(f"\n{'random objects':<16}{'held-out families':>22}" + ''.join(f"{name:>22}" for name in names))
    for fraction, summary in rows:
        final = summary['final']
        cells = [f"{final['correct']}/{final['total']} = {100 * final['iou_success']:.1f}%"]
        cells += [f"{r['correct']}/{r['total']} = {100 * r['iou_success']:.1f}%"
                  for r in (summary['outside'][name] for name in names)]
        print(f"{fraction:<16.0%}" + ''.join(f"{cell:>22}" for cell in cells))
    ceilings = rows[0][1]['outside']
    print(f"{'labels, sharp':<16}{'':>22}" + ''.join(f"{100 * ceilings[n]['ceiling_sharp']:>21.1f}%" for n in names))
    with open(os.path.join(args.out, 'random_objects.json'), 'w') as handle:
        json.dump([{'random_fraction': f, 'held_out': s['final']['correct'], 'total': s['final']['total'],
                    'outside': s['outside']} for f, s in rows], handle, indent=2)
    return rows


if __name__ == '__main__':
    main()
