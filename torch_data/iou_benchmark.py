"""The paper's IoU protocol (section IV-B, Table II) and cross-evaluation (Table III).

Table II: for each run, 10 of the 49 families are held out (``torch_data.family_split(run)``,
covering the categories), GG-CNN is trained on the other 39 and evaluated on generated scenes of
the held-out families with GG-CNN's rule (one grasp per image, IoU > 0.25 and angle difference
<= 30 degrees against any ground-truth rectangle); reported as correctly predicted grasps, count
and %, per run and on average, with the curve of held-out success against training steps
(``--out``/curves.png). The figure of a run is its model after the last step.

    .venv/bin/python benchmarks/iou_benchmark.py                    # CPU size, about 1 h on 2 cores
    .venv/bin/python benchmarks/iou_benchmark.py --full             # the paper's schedule (GPU)
    .venv/bin/python benchmarks/iou_benchmark.py --recipes paper_medium cpu --runs 1 --steps 1500
                                                  # the recipes side by side, same split, same run

(``python -m torch_data.iou_benchmark`` and the installed ``sgmgrasp-iou-benchmark`` are the
same command; ``benchmarks/iou_benchmark.py`` is a thin script over this module.)

CPU size: recipe ``cpu`` (torch_data/recipes.py), 2 splits, 3500 steps of batch 8 and 250
held-out scenes each. ``--full``: recipe ``paper``, 5 splits, 12,000 training images, 30 epochs
of 1000 batches of 8, 3,000 held-out scenes per split. ``--recipes paper_medium cpu`` trains
the paper's recipe and the CPU one on the same splits and held-out scenes, in one run.

Table III: train on, or evaluate on, a Cornell- or Jacquard-layout folder you already have:

    ... iou_benchmark.py --train-dir cornell/ --format cornell          # test: rc held-out
    ... iou_benchmark.py --test-dir jacquard/ --format jacquard --test-limit 100
    ... iou_benchmark.py --load model.pt --test-dir cornell/ --format cornell
"""

import argparse
import json
import os
import time

import torch

from .dataset import RcStreamDataset
from .splits import family_split
from .evaluate import inputs_of
from .evaluation import evaluate_held_out
from .folders import open_folder
from .items import INPUTS
from .models import load_ggcnn
from .recipes import RECIPES
from .cache import CachedSamples, make_loader
from .train import train

CPU_DEFAULTS = dict(recipes=['cpu'], runs=2, epochs=1, batches_per_epoch=3500, steps=None,
                    test_samples=250, eval_every=500)
FULL_DEFAULTS = dict(recipes=['paper'], runs=5, epochs=30, batches_per_epoch=1000, steps=None,
                     test_samples=3000, eval_every=1000)


def build_parser():
    parser = argparse.ArgumentParser(prog='python -m torch_data.iou_benchmark',
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--full', action='store_true', help="the paper's schedule (GPU)")
    parser.add_argument('--recipes', nargs='+', choices=sorted(RECIPES),
                        help='training recipes, each trained and scored on every split')
    parser.add_argument('--runs', type=int, help='family splits (CPU 2, full 5)')
    parser.add_argument('--epochs', type=int)
    parser.add_argument('--batches-per-epoch', type=int)
    parser.add_argument('--steps', type=int, help='training steps per run (overrides epochs)')
    parser.add_argument('--eval-every', type=int, help='held-out curve: steps between points')
    parser.add_argument('--cache', type=int, help="training samples generated once "
                                                  "(default: the recipe's; full: 12000)")
    parser.add_argument('--test-samples', type=int, help='held-out scenes per run')
    parser.add_argument('--config', type=json.loads, help='extra native config as JSON')
    parser.add_argument('--precision', default='fp32', choices=('fp32', 'bf16'))
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 2,
                        help='DataLoader workers generating samples (default: all cores)')
    parser.add_argument('--format', choices=('cornell', 'jacquard'), default='cornell',
                        help='layout of --train-dir/--test-dir')
    parser.add_argument('--train-dir', help='train on this folder instead of generated data')
    parser.add_argument('--test-dir', help='evaluate on this folder instead of held-out scenes')
    parser.add_argument('--test-limit', type=int, default=None,
                        help='first N images of --test-dir (Table III used 100)')
    parser.add_argument('--crop', type=int, help="network input (default: the recipe's)")
    parser.add_argument('--inputs', choices=INPUTS,
                        help="what the network sees (default: the recipe's depth; with --load, "
                             "what the loaded network takes): depth, rgb or rgbd")
    parser.add_argument('--batch-size', type=int)
    parser.add_argument('--val-samples', type=int, default=20,
                        help='with --train-dir and --test-dir: validation images of the folder')
    parser.add_argument('--load', help='evaluate this state dict instead of training')
    parser.add_argument('--device', default='cuda' if torch.cuda.is_available() else 'cpu')
    parser.add_argument('--out', default='out/iou_benchmark', help='checkpoints and results')
    parser.add_argument('--no-progress', action='store_true')
    return parser


def resolve(args):
    defaults = FULL_DEFAULTS if args.full else CPU_DEFAULTS
    for key, value in defaults.items():
        if getattr(args, key, None) is None:
            setattr(args, key, value)
    if (args.train_dir or args.load) and args.test_dir:
        args.runs = 1               # no generated data involved: the family split is moot
    for name in ('runs', 'test_samples', 'workers'):
        if getattr(args, name) < (0 if name == 'workers' else 1):
            raise SystemExit(f"--{name.replace('_', '-')} must be >= 1")
    return args


def recipe_of(args, name):
    overrides = {key: getattr(args, key) for key in ('crop', 'cache', 'batch_size', 'inputs')
                 if getattr(args, key) is not None}
    return RECIPES[name].with_changes(**overrides)


def schedule(args):
    """(epochs, batches_per_epoch, steps) of one run."""
    if args.steps is not None:
        return 1, args.steps, args.steps
    return args.epochs, args.batches_per_epoch, None


def run_once(args, run, recipe):
    progress = not args.no_progress
    generated_test = not args.test_dir
    generated_train = not (args.train_dir or args.load)
    test_ids = family_split(run)[1] if (generated_test or generated_train) else None
    extra = args.config or {}
    common = dict(crop=recipe.crop, test_families=test_ids)
    model = None
    if args.load:
        model = load_ggcnn(torch.load(args.load, map_location='cpu'))
        recipe = recipe.with_changes(inputs=inputs_of(model))
    started = time.perf_counter()
    if generated_test:
        test_set = CachedSamples(
            RcStreamDataset(10_000 + run, split='test', inputs=recipe.inputs, config={
                **recipe.native_config(training=False), **extra}, **common),
            args.test_samples, args.workers, f'run {run + 1}: held-out set', progress)
    else:
        test_set = open_folder(args.test_dir, args.format, recipe.crop, args.test_limit,
                               recipe.inputs)
    test_loader = make_loader(test_set, 16, 0)
    torch.manual_seed(run)
    history, seconds = [], 0.0
    if model is not None:
        model.to(args.device, memory_format=torch.channels_last)
        final = evaluate_held_out(model, test_loader, args.device, args.precision)
    else:
        model = recipe.model()
        if args.train_dir:
            train_set = open_folder(args.train_dir, args.format, recipe.crop, inputs=recipe.inputs)
            loader = make_loader(train_set, recipe.batch_size, args.workers, shuffle=True)
            val_loader = test_loader if generated_test else make_loader(
                open_folder(args.train_dir, args.format, recipe.crop, args.val_samples,
                            recipe.inputs), 16, 0)
        else:
            stream = RcStreamDataset(run, split='train', **recipe.stream_options(), config={
                **recipe.native_config(training=True), **extra}, **common)
            if recipe.cache:
                torch.set_num_threads(os.cpu_count() or 1)   # generation is over by then
                cached = CachedSamples(stream, recipe.cache, args.workers,
                                       f'run {run + 1}: training set', progress)
                loader = make_loader(cached, recipe.batch_size, 0, shuffle=True, seed=run)
            else:
                torch.set_num_threads(max(1, (os.cpu_count() or 1) - args.workers))
                loader = make_loader(stream, recipe.batch_size, args.workers)
            val_loader = test_loader
        epochs, per_epoch, steps = schedule(args)
        result = train(model, loader, val_loader, epochs=epochs, batches_per_epoch=per_epoch,
                       steps=steps, device=args.device,
                       out_dir=os.path.join(args.out, f'{recipe.name}_run{run + 1}'),
                       progress=progress, eval_every=args.eval_every,
                       precision=args.precision, seed=run, **recipe.training_options())
        history = result['history']
        final = result['final'] if val_loader is test_loader else \
            evaluate_held_out(model, test_loader, args.device, args.precision)
    seconds = time.perf_counter() - started
    return {'recipe': recipe.name, 'run': run + 1, 'test_families': test_ids,
            'correct': final['correct'], 'total': final['total'],
            'percent': 100 * final['iou_success'], 'seconds': seconds,
            'curve': [(entry['steps'], entry['iou_success']) for entry in history]}


def save_curves(results, path):
    """Held-out success against steps for the runs that evaluated while training. Returns
    False, writing nothing, where none did (a --load run, or one with no evaluation)."""
    with_curves = [result for result in results if result['curve']]
    if not with_curves:
        return False
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    figure, axis = plt.subplots(figsize=(7, 4.5))
    for result in with_curves:
        steps, success = zip(*result['curve'])
        axis.plot(steps, [100 * s for s in success], marker='o',
                  label=f"{result['recipe']}, run {result['run']}")
    axis.set(xlabel='training step (batch of 8)', ylabel='held-out IoU success [%]',
             ylim=(0, 100), title='GG-CNN on held-out families')
    axis.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return True


def main(argv=None):
    args = resolve(build_parser().parse_args(argv))
    os.makedirs(args.out, exist_ok=True)
    train_source = args.train_dir or 'generated (39 train families)'
    test_source = args.test_dir or 'generated (10 held-out families)'
    print(f"train: {train_source}; test: {test_source}; device {args.device}")
    results = []
    for name in args.recipes:
        recipe = recipe_of(args, name)
        epochs, per_epoch, steps = schedule(args)
        print(f"recipe {name}: {steps or epochs * per_epoch} steps of batch "
              f"{recipe.batch_size}, crop {recipe.crop}, cache {recipe.cache or 'none'}")
        print(f"{'run':>3}  {'correctly predicted grasps':>26}  {'[%]':>5}  {'time':>7}  "
              f"held-out families")
        for run in range(args.runs):
            result = run_once(args, run, recipe)
            results.append(result)
            print(f"{result['run']:>3}  {result['correct']:>12}/{result['total']:<13}  "
                  f"{result['percent']:>5.1f}  {result['seconds'] / 60:>5.1f}m  "
                  f"{result['test_families']}", flush=True)
        mine = [r for r in results if r['recipe'] == name]
        average = sum(r['percent'] for r in mine) / len(mine)
        pooled = (sum(r['correct'] for r in mine), sum(r['total'] for r in mine))
        print(f"{name}: average of runs {average:.1f}%  (pooled {pooled[0]}/{pooled[1]})")
    if not save_curves(results, os.path.join(args.out, 'curves.png')):
        print("no held-out curve (no evaluation during training): curves.png not written")
    with open(os.path.join(args.out, 'results.json'), 'w') as handle:
        json.dump({'args': vars(args), 'runs': results}, handle, indent=2)
    return results


if __name__ == '__main__':
    main()
