"""The paper's IoU protocol (section IV-B, Table II) and cross-evaluation (Table III).

Table II: for each run, 10 of the 49 families are held out (``torch_data.family_split(run)``,
covering the categories), GG-CNN is trained on the other 39 and evaluated on generated scenes of
the held-out families; reported as correctly predicted grasps (IoU > 0.25 and <= 30 degrees
against any ground-truth rectangle), count and %, per run and on average.

    PYTHONPATH=pybind:. .venv/bin/python benchmarks/iou_benchmark.py            # CPU-sized
    PYTHONPATH=pybind:. .venv/bin/python benchmarks/iou_benchmark.py --full     # paper size

Table III: train on, or evaluate on, a Cornell- or Jacquard-layout folder you already have:

    ... iou_benchmark.py --train-dir cornell/ --format cornell          # test: rc held-out
    ... iou_benchmark.py --test-dir jacquard/ --format jacquard --test-limit 100
    ... iou_benchmark.py --load model.pt --test-dir cornell/ --format cornell

The CPU default is a smoke-sized version of the protocol (small images, few steps; a few
minutes on two cores): its percentages say nothing about the data's quality. ``--full`` uses
the paper's sizes: 5 runs, 12k training images, 30 epochs x 1000 batches of 8 (for a GPU).
"""

import argparse
import json
import os
import sys
import time

import torch

sys.path[:0] = [os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'pybind'),
                os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')]

from torch_data.dataset import RcStreamDataset, family_split  # noqa: E402
from torch_data.evaluation import evaluate_iou  # noqa: E402
from torch_data.folders import open_folder  # noqa: E402
from torch_data.models import GGCNN  # noqa: E402
from torch_data.train import make_loader, train  # noqa: E402

CPU_NATIVE = {'width': 320, 'height': 240, 'focal_px': 271.5, 'cx': 159.5, 'cy': 119.5}
CPU_DEFAULTS = dict(runs=2, crop=192, epochs=1, batches_per_epoch=40, train_samples=None,
                    test_samples=40, val_samples=20, config=CPU_NATIVE)
FULL_DEFAULTS = dict(runs=5, crop=300, epochs=30, batches_per_epoch=1000, train_samples=12000,
                     test_samples=3000, val_samples=250, config=None)


def build_parser():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--full', action='store_true', help="the paper's sizes (GPU)")
    parser.add_argument('--runs', type=int, help='family splits (CPU 2, full 5)')
    parser.add_argument('--crop', type=int, help='network input (CPU 192, full 300)')
    parser.add_argument('--epochs', type=int)
    parser.add_argument('--batches-per-epoch', type=int)
    parser.add_argument('--batch-size', type=int, default=8)
    parser.add_argument('--lr', type=float, default=1e-3)
    parser.add_argument('--train-samples', type=int,
                        help='fixed training set size (default: endless stream on CPU, 12000 full)')
    parser.add_argument('--test-samples', type=int, help='held-out evaluation scenes per run')
    parser.add_argument('--val-samples', type=int, help='per-epoch validation scenes')
    parser.add_argument('--config', type=json.loads, help='native config as JSON')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--format', choices=('cornell', 'jacquard'), default='cornell',
                        help='layout of --train-dir/--test-dir')
    parser.add_argument('--train-dir', help='train on this folder instead of generated data')
    parser.add_argument('--test-dir', help='evaluate on this folder instead of held-out scenes')
    parser.add_argument('--test-limit', type=int, default=None,
                        help='first N images of --test-dir (Table III used 100)')
    parser.add_argument('--load', help='evaluate this state dict instead of training')
    parser.add_argument('--device', default='cuda' if torch.cuda.is_available() else 'cpu')
    parser.add_argument('--out', default='out/iou_benchmark', help='checkpoints and results')
    parser.add_argument('--no-progress', action='store_true')
    return parser


def resolve(args):
    defaults = FULL_DEFAULTS if args.full else CPU_DEFAULTS
    for key, value in defaults.items():
        if getattr(args, key) is None:
            setattr(args, key, value)
    if (args.train_dir or args.load) and args.test_dir:
        args.runs = 1               # no generated data involved: the family split is moot
    return args


def run_once(args, run):
    generated = not (args.test_dir and (args.train_dir or args.load))
    test_ids = family_split(run)[1] if generated else None
    common = dict(crop=args.crop, config=args.config, test_families=test_ids)
    if args.test_dir:
        test_set = open_folder(args.test_dir, args.format, args.crop, args.test_limit)
    else:
        test_set = RcStreamDataset(10_000 + run, split='test', length=args.test_samples, **common)
    torch.manual_seed(run)
    model = GGCNN()
    seconds = 0.0
    if args.load:
        model.load_state_dict(torch.load(args.load, map_location='cpu'))
    else:
        if args.train_dir:
            train_set = open_folder(args.train_dir, args.format, args.crop)
            val_set = open_folder(args.train_dir, args.format, args.crop, args.val_samples)
        else:
            train_set = RcStreamDataset(run, split='train', length=args.train_samples, **common)
            val_set = RcStreamDataset(20_000 + run, split='test', length=args.val_samples,
                                      **common)
        started = time.perf_counter()
        train(model, make_loader(train_set, args.batch_size, args.workers, shuffle=True),
              make_loader(val_set, args.batch_size, min(args.workers, 1)),
              epochs=args.epochs, batches_per_epoch=args.batches_per_epoch, lr=args.lr,
              device=args.device, out_dir=os.path.join(args.out, f'run{run}'),
              progress=not args.no_progress)
        seconds = time.perf_counter() - started
    correct, total = evaluate_iou(model, make_loader(test_set, args.batch_size,
                                                     min(args.workers, 1)), args.device)
    return {'run': run + 1, 'test_families': test_ids, 'correct': correct, 'total': total,
            'percent': 100 * correct / total if total else 0.0, 'train_seconds': seconds}


def main(argv=None):
    args = resolve(build_parser().parse_args(argv))
    os.makedirs(args.out, exist_ok=True)
    train_source = args.train_dir or 'generated (39 train families)'
    test_source = args.test_dir or 'generated (10 held-out families)'
    print(f"train: {train_source}; test: {test_source}; device {args.device}; crop {args.crop}; "
          f"{args.epochs} epoch(s) x {args.batches_per_epoch} batches of {args.batch_size}")
    results = []
    print(f"{'run':>3}  {'correctly predicted grasps':>26}  {'[%]':>5}  held-out families")
    for run in range(args.runs):
        result = run_once(args, run)
        results.append(result)
        print(f"{result['run']:>3}  {result['correct']:>12}/{result['total']:<13}  "
              f"{result['percent']:>5.1f}  {result['test_families']}", flush=True)
    correct = sum(r['correct'] for r in results)
    total = sum(r['total'] for r in results)
    average = sum(r['percent'] for r in results) / len(results)
    print(f"average of runs: {average:.1f}%  (pooled {correct}/{total})")
    with open(os.path.join(args.out, 'results.json'), 'w') as handle:
        json.dump({'args': vars(args), 'runs': results, 'average_percent': average}, handle,
                  indent=2)
    return results


if __name__ == '__main__':
    main()
