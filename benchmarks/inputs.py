"""Depth against RGB-D input, with `make run`'s budget, in one run: the same recipe (`cpu`),
seeds, schedule and held-out families, GG-CNN trained once on the depth (its input) and once on
the colour camera's image stacked behind it (`--inputs rgbd`), each scored with GG-CNN's IoU
rule on the same held-out scenes and on both outside-shape sets:

    .venv/bin/python benchmarks/inputs.py                       # make run twice: ~30 min on 2 idle cores
    .venv/bin/python benchmarks/inputs.py --steps 300 --outside-scenes 100   # a quick look

Options it does not know go to torch_data.train unchanged (``--cache 500``, ``--config ...``).

Writes benchmarks/results/inputs.json (every % with its count) and prints the table that
docs/training.md ("RGB and RGB-D input") quotes. The training runs go to out/inputs/<inputs>.
"""
import argparse
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from machine import cpu_name  # noqa: E402
from torch_data.train import main as train_main  # noqa: E402

INPUTS = ('depth', 'rgbd')


def counts(score):
    return {'correct': score['correct'], 'total': score['total'],
            'percent': 100 * score['correct'] / score['total'] if score['total'] else 0.0}


def measure(inputs, args):
    """The training run of ``inputs`` with make run's options; its figures with their counts."""
    out = os.path.join(args.out, inputs)
    started = time.perf_counter()
    summary = train_main(['--recipe', 'cpu', '--steps', str(args.steps), '--eval-every',
                          str(args.eval_every), '--val-samples', str(args.val_samples),
                          '--workers', str(args.workers), '--outside-scenes',
                          str(args.outside_scenes), '--inputs', inputs, '--fresh', '--out', out,
                          *(['--no-progress'] if args.no_progress else []), *args.train_args])
    return {'inputs': inputs, 'wall_s': time.perf_counter() - started,
            'held_out': counts(summary['final']),
            'curve': [{'steps': entry['steps'], 'correct': entry['correct'],
                       'total': entry['total']} for entry in summary['history']],
            'outside': {name: counts(score) for name, score in summary.get('outside', {}).items()},
            'generated_per_second': summary['generated_per_second']}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--steps', type=int, default=1500, help="make run's 1500")
    parser.add_argument('--eval-every', type=int, default=250)
    parser.add_argument('--val-samples', type=int, default=200)
    parser.add_argument('--outside-scenes', type=int, default=500)
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--out', default=os.path.join(ROOT, 'out', 'inputs'))
    parser.add_argument('--results', default=os.path.join(ROOT, 'benchmarks', 'results',
                                                          'inputs.json'))
    parser.add_argument('--no-progress', action='store_true')
    # Any other option goes to torch_data.train as it is (e.g. --config, --cache, --crop).
    args, args.train_args = parser.parse_known_args(argv)
    runs = [measure(inputs, args) for inputs in INPUTS]
    commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    record = {'recipe': 'cpu', 'steps': args.steps, 'val_samples': args.val_samples,
              'outside_scenes': args.outside_scenes, 'commit': commit, 'cpu': cpu_name(),
              'runs': runs}
    with open(args.results, 'w') as handle:
        json.dump(record, handle, indent=1)
    sets = sorted(runs[0]['outside'])
    print(f"\n{'inputs':<7} {'held-out':>16}" + ''.join(f" {name:>18}" for name in sets))
    for run in runs:
        cells = [run['held_out']] + [run['outside'][name] for name in sets]
        print(f"{run['inputs']:<7}" + ''.join(
            f" {c['correct']:>5}/{c['total']:<5} {c['percent']:5.1f}%" for c in cells))
    print(f"wrote {args.results}")
    return record


if __name__ == '__main__':
    main()
