"""How well GG-CNN fits its own training images, against how well it does on held-out objects.

Trains a recipe (default ``cpu``, the main job's) on the first N of its cached training scenes,
for several N, and then scores GG-CNN's rule (``torch_data.evaluation``, unchanged: one grasp per
image, IoU > 0.25, angle <= 30 degrees) twice: on up to ``--own-samples`` of those N training
crops, evenly spaced, unaugmented and against their own training labels; and on ``make run``'s
held-out set (seed 1, ``family_split(0)``, the paper's label density). A network that scores
much better on its own crops than on held-out ones overfits; one that scores about the same on
both underfits, and more images or steps of the same recipe will not lift it.

Training labels are pruned on the recipe's tiles (``cpu``: 32 x 24), so they hold more
rectangles than held-out labels (16 x 12) and are easier to hit: the own-crop figure is an
upper bound of what the network has learnt of its training images.

    .venv/bin/python benchmarks/training_fit.py                      # N = 64, 256, 1500; 1500 steps
    .venv/bin/python benchmarks/training_fit.py --train-sizes 1500 --steps 3500

With N = 1500, 1500 steps and the default variant this is ``make run``'s training exactly (same
scenes, seeds and recipe), so its held-out figure is ``make run``'s.

``--variants`` asks what limits the fit, on the same scenes, steps and held-out set:

* ``recipe``: the recipe's own network (the default; ``cpu``: ``uniform32``);
* ``ggcnn``: GG-CNN's filter sizes (32, 16, 8, 8, 16, 32), the ``paper`` recipe's network;
* ``uniform32``: 32 channels in every layer (2.5x the parameters, about 1.15x the step time);
* ``wide``: GG-CNN's shape at twice its channels (64, 32, 16, 16, 32, 64; about 2.3x the step);
* ``best-label``: GG-CNN trained on each crop's best rectangle alone (the annotator's lowest
  score; the scenes hold one object, so it is the best rectangle of that object), its target
  maps redrawn from it with quality 1: labels that cannot disagree with each other.

Own crops are scored against their full training labels for every variant, so the own-crop
column compares the same thing throughout.

    .venv/bin/python benchmarks/training_fit.py --train-sizes 1500 \
        --variants ggcnn uniform32 wide best-label
"""

import argparse
import os
import time

import numpy as np
import torch

from torch_data.dataset import RcStreamDataset
from torch_data.evaluation import evaluate_held_out
from torch_data.models import FILTER_SIZES, GGCNN
from torch_data.recipes import RECIPES
from torch_data.cache import CachedSamples, make_loader
from torch_data.evaluation import describe_misses
from torch_data.targets import TARGET_MAPS, draw_targets
from torch_data.train import train

# Variant name -> (GG-CNN filter sizes, None = the recipe's; training labels).
VARIANTS = {
    'recipe': (None, 'all'),
    'ggcnn': (FILTER_SIZES, 'all'),
    'uniform32': ((32,) * 6, 'all'),
    'wide': ((64, 32, 16, 16, 32, 64), 'all'),
    'best-label': (FILTER_SIZES, 'best'),
}


class BestRectangleTargets(torch.utils.data.Dataset):
    """A cached set whose target maps are redrawn from each crop's first (best-scored)
    rectangle alone, with quality 1; depth, grasps and everything else unchanged."""

    def __init__(self, cached):
        self.cached = cached

    def __len__(self):
        return len(self.cached)

    def __getitem__(self, index):
        item = dict(self.cached[index])
        shape = tuple(item['pos'].shape[-2:])
        rectangles = item['grasps'][:min(1, int(item['num_grasps']))].numpy().astype(np.float64)
        maps = draw_targets(rectangles, shape, np.ones(len(rectangles)))
        for name, values in zip(TARGET_MAPS, maps):
            item[name] = torch.from_numpy(values).view(item[name].shape)
        return item


def evenly_spaced(count, limit):
    """Up to ``limit`` indices spread evenly over range(count)."""
    stride = max(1, count // limit)
    return list(range(0, count, stride))[:limit]


def fit_one(recipe, cached, held_out_loader, size, steps, own_samples, progress,
            variant='recipe'):
    """Train a variant on the first ``size`` cached scenes; GG-CNN's rule on own (full
    training labels) and held-out crops."""
    filter_sizes, labels = VARIANTS[variant]
    training = BestRectangleTargets(cached) if labels == 'best' else cached
    subset = torch.utils.data.Subset(training, range(size))
    loader = make_loader(subset, recipe.batch_size, 0, shuffle=True, seed=0)
    torch.manual_seed(0)
    model = GGCNN(filter_sizes=filter_sizes or recipe.filter_sizes)
    result = train(model, loader, held_out_loader, steps=steps, eval_every=steps,
                   progress=progress, seed=0, **recipe.training_options())
    own = torch.utils.data.Subset(cached, evenly_spaced(size, own_samples))
    return {'variant': variant, 'train_size': size, 'steps': steps, 'held_out': result['final'],
            'own': evaluate_held_out(model, make_loader(own, 16, 0)),
            'train_seconds': result['train_seconds']}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--recipe', default='cpu', choices=sorted(RECIPES))
    parser.add_argument('--train-sizes', type=int, nargs='+', default=[64, 256, 1500],
                        help='training scenes of each run (the first N of one cached set)')
    parser.add_argument('--variants', nargs='+', default=['recipe'], choices=sorted(VARIANTS),
                        help='model / label variants, each trained at every size')
    parser.add_argument('--steps', type=int, default=1500, help='training steps of each run')
    parser.add_argument('--own-samples', type=int, default=200,
                        help='training crops scored per run')
    parser.add_argument('--test-samples', type=int, default=200, help='held-out scenes')
    parser.add_argument('--augment', action=argparse.BooleanOptionalAction, default=None,
                        help="random symmetries of each training crop (default: the recipe's)")
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 2)
    parser.add_argument('--no-progress', action='store_true')
    args = parser.parse_args(argv)
    for name in ('steps', 'own_samples', 'test_samples'):
        if getattr(args, name) < 1:
            raise SystemExit(f"--{name.replace('_', '-')} must be >= 1")
    if min(args.train_sizes) < 1:
        raise SystemExit('--train-sizes must all be >= 1')
    recipe = RECIPES[args.recipe]
    if args.augment is not None:
        recipe = recipe.with_changes(augment=args.augment)
    progress = not args.no_progress
    torch.set_num_threads(os.cpu_count() or 1)
    started = time.perf_counter()
    held_out = CachedSamples(
        RcStreamDataset(1, split='test', crop=recipe.crop,
                        config=recipe.native_config(training=False)),
        args.test_samples, args.workers, 'held-out set', progress)
    cached = CachedSamples(
        RcStreamDataset(0, split='train', crop=recipe.crop, **recipe.stream_options(),
                        config=recipe.native_config(training=True)),
        max(args.train_sizes), args.workers, 'training set', progress)
    held_out_loader = make_loader(held_out, 16, 0)
    print(f"recipe {recipe.name} (augment {recipe.augment}), {args.steps} steps of batch "
          f"{recipe.batch_size}; GG-CNN's rule on own training crops (training labels) and on "
          f"{len(held_out)} held-out scenes (seed 1, family_split(0)); generation "
          f"{time.perf_counter() - started:.0f} s")
    print(f"{'variant':>10}  {'train scenes':>12}  {'own crops':>11}  {'held-out':>11}  "
          f"{'train s':>7}  detections on own crops")
    results = []
    for size in args.train_sizes:
        for variant in args.variants:
            result = fit_one(recipe, cached, held_out_loader, size, args.steps,
                             args.own_samples, progress, variant)
            results.append(result)
            own, held = result['own'], result['held_out']
            print(f"{variant:>10}  {size:>12}  {own['correct']:>5}/{own['total']:<5}  "
                  f"{held['correct']:>5}/{held['total']:<5}  {result['train_seconds']:>7.0f}  "
                  f"{describe_misses(own) or 'no detection'}", flush=True)
    return results


if __name__ == '__main__':
    main()
