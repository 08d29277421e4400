"""The CPU training step of the `paper` and `cpu` recipes, variant by variant, in one run.

A step is what ``torch_data.training.train`` does per batch: GG-CNN's forward pass, the recipe's
loss, backward and Adam. Variants: the memory layout (contiguous, channels_last), torch.compile
(off, on), bf16 autocast (off, on: shown also where it is emulated, which is why
``--precision auto`` picks it only on CPUs with AVX512-BF16 or AMX) and the torch thread count.
Rounds alternate the variants, so a change of the machine's load hits them alike; each figure
is the median step time over the rounds. The data path, a batch of 8 read from an in-memory
cached set (``CachedSamples``: sparse maps expanded, collated), is timed beside it.

    .venv/bin/python benchmarks/train_step.py [--rounds 5] [--steps 20] [--json PATH]
"""

import argparse
import itertools
import json
import os
import platform
import statistics
import subprocess
import sys
import time

import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from benchmarks.machine import cpu_name  # noqa: E402
from torch_data.cache import CachedSamples  # noqa: E402
from torch_data.evaluation import precision_autocast  # noqa: E402
from torch_data.folders import collate_grasps  # noqa: E402
from torch_data.order import StepBatchSampler  # noqa: E402
from torch_data.recipes import RECIPES  # noqa: E402
from torch_data.targets import TARGET_MAPS  # noqa: E402

BATCH = 8


def synthetic_batch(crop, generator):
    """A batch shaped as the recipe's: depth, sparse-ish targets (a labelled square)."""
    x = torch.rand(BATCH, 1, crop, crop, generator=generator) - 0.5
    pos = torch.zeros(BATCH, 1, crop, crop)
    pos[:, :, crop // 3:crop // 2, crop // 3:crop // 2] = 1.0
    return x, [pos, torch.ones_like(pos), torch.zeros_like(pos), pos * 0.3]


def make_step(recipe, layout, compiled, precision):
    torch.manual_seed(0)
    model = recipe.model()
    model.to(memory_format=layout)
    optimiser = torch.optim.Adam(model.parameters(), lr=recipe.lr)
    forward = torch.compile(model) if compiled else model
    options = recipe.training_options()

    def step(x, targets):
        with precision_autocast('cpu', precision):
            loss = model.loss_of(forward(x.contiguous(memory_format=layout)), targets,
                                 options['positive_weight'], options['width_weight'],
                                 options['balance_crops'])['loss']
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        return loss.item()
    return step


def time_steps(step, batch, count):
    started = time.perf_counter()
    for _ in range(count):
        step(*batch)
    return (time.perf_counter() - started) / count


def time_data_path(crop, count):
    """Seconds per batch of BATCH read from a cached set of GG-CNN items."""
    generator = torch.Generator().manual_seed(1)
    items = []
    for index in range(32):
        x, targets = synthetic_batch(crop, generator)
        item = {'x': x[0], 'grasps': torch.zeros(64, 4, 2), 'num_grasps': torch.tensor(1),
                'index': torch.tensor(index)}
        item.update({name: target[0] for name, target in zip(TARGET_MAPS, targets)})
        items.append(item)
    cache = CachedSamples.__new__(CachedSamples)
    cache.items = [CachedSamples._pack(item) for item in items]
    loader = torch.utils.data.DataLoader(cache, batch_sampler=StepBatchSampler(32, BATCH),
                                         collate_fn=collate_grasps)
    batches = iter(loader)
    started = time.perf_counter()
    for _ in range(count):
        next(batches)
    return (time.perf_counter() - started) / count


def main(argv=None):
    # Every compiled variant compiles GGCNN.forward anew (another layout, precision or thread
    # count); dynamo's default limit of 8 would quietly run the later ones eagerly.
    torch._dynamo.config.recompile_limit = 64
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--rounds', type=int, default=5)
    parser.add_argument('--steps', type=int, default=20, help='timed steps per variant a round')
    parser.add_argument('--recipes', nargs='+', default=['paper', 'cpu'])
    parser.add_argument('--threads', type=int, nargs='+', default=[1, os.cpu_count() or 1])
    parser.add_argument('--no-compile', action='store_true', help='skip torch.compile')
    parser.add_argument('--json', default=os.path.join(ROOT, 'benchmarks', 'results',
                                                       'train_step.json'))
    args = parser.parse_args(argv)
    layouts = {'contiguous': torch.contiguous_format, 'channels_last': torch.channels_last}
    variants = [(layout, compiled, precision, threads) for layout, compiled, precision, threads
                in itertools.product(layouts, (False,) if args.no_compile else (False, True),
                                     ('fp32', 'bf16'), args.threads)]
    generator = torch.Generator().manual_seed(0)
    results = []
    for name in args.recipes:
        recipe = RECIPES[name]
        batch = synthetic_batch(recipe.crop, generator)
        steps = {}
        for variant in variants:
            layout, compiled, precision, threads = variant
            torch.set_num_threads(threads)
            steps[variant] = make_step(recipe, layouts[layout], compiled, precision)
            time_steps(steps[variant], batch, 3)          # warm-up (and compilation)
        times = {variant: [] for variant in variants}
        for round_index in range(args.rounds):
            for variant in variants:
                torch.set_num_threads(variant[3])
                times[variant].append(time_steps(steps[variant], batch, args.steps))
            print(f"{name}: round {round_index + 1}/{args.rounds} done", file=sys.stderr)
        base = statistics.median(times[('channels_last', False, 'fp32', max(args.threads))])
        for variant, samples in times.items():
            layout, compiled, precision, threads = variant
            median = statistics.median(samples)
            results.append({'recipe': name, 'crop': recipe.crop, 'layout': layout,
                            'compile': compiled, 'precision': precision, 'threads': threads,
                            'step_s': median, 'samples_s': samples,
                            'ratio_to_default': median / base})
            print(f"{name:6s} {layout:13s} compile={compiled!s:5s} {precision} "
                  f"threads={threads}: {1000 * median:7.1f} ms  x{median / base:.2f}")
    torch.set_num_threads(max(args.threads))
    data = {recipe: time_data_path(RECIPES[recipe].crop, 200) for recipe in args.recipes}
    for recipe, seconds in data.items():
        print(f"{recipe}: data path {1000 * seconds:.2f} ms a batch of {BATCH}")
    commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    output = {'benchmark': 'train_step', 'commit': commit, 'machine': platform.node(),
              'cpu': cpu_name(), 'cores': os.cpu_count(), 'torch': torch.__version__,
              'batch': BATCH, 'rounds': args.rounds, 'steps_per_round': args.steps,
              'default': 'channels_last, eager, fp32, all threads (what train uses)',
              'steps': results, 'data_path_s': data}
    os.makedirs(os.path.dirname(args.json), exist_ok=True)
    with open(args.json, 'w') as handle:
        json.dump(output, handle, indent=2)
    print(f"wrote {args.json}")
    return output


if __name__ == '__main__':
    main()
