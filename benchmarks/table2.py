"""Table II on one GPU: the paper's whole protocol in one prepared run.

The protocol, unchanged: recipe ``paper`` (640 x 480, 300 px crop, GG-CNN's loss, Adam 1e-3,
batch 8), the five family splits ``family_split(0..4)``, 12,000 training images per split,
30 x 1000 batches of 8, about 3,000 held-out scenes per split labelled at the paper's density,
GG-CNN's rule (one grasp, IoU > 0.25, angle <= 30 degrees) on the model after its last step.

Built to fit a few minutes of one GPU (README, "Table II on a GPU", has the plan and the times):

* one pool of scenes for all five splits, which differ only in which families they hold out:
  a training pool (training seeds, all 49 shape families, one object a scene) and a held-out
  pool (held-out seeds); split k trains on the first 12,000 training-pool scenes of its 39
  families and is scored on the held-out-pool scenes of its 10. Generated once on
  ``--workers`` DataLoader workers and kept as dense tensors on the device;
* the five GG-CNNs train side by side as one batched model (``torch.func``: their parameters
  stacked, ``vmap`` over ``functional_call``): the loss is the sum of the five GG-CNN losses,
  which have no term in common, and Adam's update is elementwise, so each model follows
  exactly its own GG-CNN training, on its own split's batches; no ``.item()`` per step;
* held-out scoring: the network on the device, GG-CNN's post-processing and IoU rule on
  ``--workers`` worker processes (scikit-image, ``torch_data.evaluation``).

Phases are timed; the JSON (device, commit, phase times, every count, the held-out curve, the
first pool scenes' hashes) is rewritten after each phase and each curve point, so a run cut
short leaves what it finished. ``--budget-s`` stops the training early (recorded) to leave
time for scoring.

    .venv/bin/python benchmarks/table2.py --device cuda     # the run: benchmarks/results/table2_<device>.json
    .venv/bin/python benchmarks/table2.py --tiny --device cpu   # the same code path in about a minute
"""

import argparse
import hashlib
import json
import multiprocessing
import os
import subprocess
import sys
import time

import numpy as np
import torch
from torch.func import functional_call, stack_module_state, vmap

from torch_data.cache import CachedSamples
from torch_data.dataset import RcStreamDataset
from torch_data.evaluation import count_iou_successes
from torch_data.models import GGCNN
from torch_data.recipes import RECIPES, Recipe
from torch_data.splits import family_split
from torch_data.targets import TARGET_MAPS

import sgmgrasp

PAPER_TABLE = [(1, 2636, 3080), (2, 2051, 2777), (3, 2388, 2790), (4, 2545, 3080), (5, 2525, 2984)]
PAPER_AVERAGE = 81.8
RUNS = 5
FULL = {'train_images': 12000, 'epochs': 30, 'batches_per_epoch': 1000, 'test_per_split': 3000,
        'curve_points': 6, 'curve_samples': 500}
TINY = {'train_images': 16, 'epochs': 2, 'batches_per_epoch': 2, 'test_per_split': 3,
        'curve_points': 2, 'curve_samples': 3}
TRAIN_SEED, TEST_SEED = 21, 22


class FamilyTagged(RcStreamDataset):
    """The stream's items with the family of their one object (the split it may serve)."""

    def get(self, index):
        item, sample = self.get_with_sample(index)
        item['family'] = torch.tensor(sample.objects[0]['family_id'])
        return item


class PoolSamples(CachedSamples):
    KEYS = CachedSamples.KEYS + ('family',)


def pool_size(per_split, fraction, spare=True):
    """Pool scenes such that each split finds about ``per_split`` of its families, with
    ``spare``: at least that many, 4 standard deviations of the binomial share to spare."""
    mean = per_split / fraction
    return int(np.ceil(mean + (4 * np.sqrt(mean * (1 - fraction) / fraction) + 2 if spare else 0)))


def pool_dataset(split, recipe):
    """The stream a pool's scenes are the first items of: training or held-out seeds, every
    shape family."""
    dataset = FamilyTagged(TRAIN_SEED if split == 'train' else TEST_SEED, split=split,
                           test_families=list(range(sgmgrasp.SHAPE_FAMILY_COUNT)) if split == 'test' else [0],
                           crop=recipe.crop, **(recipe.stream_options() if split == 'train' else {}),
                           config=recipe.native_config(training=split == 'train'))
    if split == 'train':       # every shape family: the splits choose among them afterwards
        dataset.native_config['family_mask'] = (1 << sgmgrasp.SHAPE_FAMILY_COUNT) - 1
    return dataset


def generate_pool(split, count, recipe, workers):
    pool = PoolSamples(pool_dataset(split, recipe), count, workers, f'{split} pool')
    order = sorted(range(len(pool)), key=lambda i: int(pool[i]['index']))
    items = [pool[i] for i in order]
    families = torch.tensor([int(item['family']) for item in items])
    tensors = {key: torch.stack([item[key] for item in items]) for key in ('x',) + TARGET_MAPS}
    tensors['grasps'] = torch.stack([item['grasps'] for item in items])
    tensors['num_grasps'] = torch.stack([item['num_grasps'] for item in items])
    return tensors, families, pool.seconds


def item_hash(tensors, i):
    digest = hashlib.sha256()
    for key in ('x',) + TARGET_MAPS + ('grasps',):
        digest.update(tensors[key][i].numpy().tobytes())
    return digest.hexdigest()[:16]


def split_indices(families, run, count, held_out):
    """The first ``count`` pool scenes of split ``run``'s training (or held-out) families."""
    train, test = family_split(run)
    wanted = torch.tensor(test if held_out else train)
    chosen = torch.nonzero(torch.isin(families, wanted)).flatten()[:count]
    if len(chosen) < count and not held_out:
        raise RuntimeError(f"split {run + 1}: the pool holds {len(chosen)} < {count} training scenes")
    return chosen


class FiveModels:
    """Five GG-CNNs as one batched model: stacked parameters, vmap over the functional call."""

    def __init__(self, device, seeds):
        models = []
        for seed in seeds:
            torch.manual_seed(seed)
            models.append(GGCNN().to(device))
        self.base = GGCNN().to('meta')
        params, buffers = stack_module_state(models)
        self.params = {name: p.detach().requires_grad_() for name, p in params.items()}
        self.buffers = buffers
        self.forward = vmap(lambda p, b, x: functional_call(self.base, (p, b), (x,)))

    def loss(self, x, targets):
        """Sum over the models of GG-CNN's loss (its compute_loss with GG-CNN's defaults: the
        mean squared error of each map, summed); the per-model losses, detached."""
        predictions = self.forward(self.params, self.buffers, x)
        per_model = sum(((p - t) ** 2).mean(dim=(1, 2, 3, 4)) for p, t in zip(predictions, targets))
        return per_model.sum(), per_model.detach()

    def predict(self, x):
        with torch.no_grad():
            return self.forward(self.params, self.buffers, x)


def score(five, test, chosen, device, limit, pool, round_jobs):
    """Per split: (correct, total) of GG-CNN's rule on its held-out scenes (the first ``limit``)."""
    sizes = [min(limit, len(c)) for c in chosen]
    counts = [[0, size] for size in sizes]
    jobs = []

    def flush(pending):
        for (run, _), correct in zip(pending, pool.map(count_iou_successes, [job for _, job in pending])):
            counts[run][0] += correct
        pending.clear()

    for start in range(0, max(sizes), 16):
        rows = [c[start:start + 16] for c in chosen]
        width = max(len(r) for r in rows)
        if width == 0:
            break
        padded = torch.stack([torch.cat([r, r[:1].repeat(width - len(r))]) if len(r) else
                              torch.zeros(width, dtype=torch.long) for r in rows])
        x = test['x'].index_select(0, padded.flatten().to(test['x'].device)).view(RUNS, width, *test['x'].shape[1:])
        maps = [m.float().cpu().numpy() for m in five.predict(x.to(device))]
        for run in range(RUNS):
            keep = min(len(rows[run]), max(0, sizes[run] - start))
            if keep:
                index = rows[run][:keep]
                jobs.append((run, ([m[run, :keep] for m in maps], test['grasps'][index].numpy(),
                                   test['num_grasps'][index].numpy())))
            if len(jobs) >= round_jobs:   # a round at a time: bounded host memory
                flush(jobs)
    flush(jobs)
    return counts


def device_name(device):
    if device.startswith('cuda'):
        return torch.cuda.get_device_name(torch.device(device))
    return f'cpu ({os.cpu_count()} cores)'


def commit():
    try:
        return subprocess.run(['git', 'rev-parse', 'HEAD'], capture_output=True, text=True,
                              cwd=os.path.dirname(os.path.abspath(__file__)), check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return 'unknown'


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--device', default='cuda', help="'cuda' (the run) or 'cpu'")
    parser.add_argument('--tiny', action='store_true', help='a few scenes and steps, same code path')
    parser.add_argument('--workers', type=int, default=max(1, (os.cpu_count() or 2) - 1))
    parser.add_argument('--budget-s', type=float, default=None,
                        help='stop training after this many seconds of the whole run (scoring follows)')
    parser.add_argument('--json', help='default: benchmarks/results/table2_<device>.json '
                                       '(--tiny: out/table2/table2_tiny.json)')
    parser.add_argument('--log', help='default: next to the JSON')
    args = parser.parse_args(argv)
    if args.device.startswith('cuda') and not torch.cuda.is_available():
        raise SystemExit(f"--device {args.device}: no CUDA device is available here "
                         f"(torch {torch.__version__}, torch.cuda.is_available() is False); "
                         f"use --device cpu")
    if args.workers < 1:
        raise SystemExit('--workers must be >= 1')
    size = TINY if args.tiny else FULL
    recipe = RECIPES['paper']
    # FiveModels trains with GG-CNN's loss and Adam at the recipe's rate: the paper's recipe.
    ggcnn = Recipe(recipe.name)   # every option GG-CNN's, the training loop's and dataset's defaults
    assert (recipe.training_options(), recipe.stream_options()) == \
        ({**ggcnn.training_options(), 'lr': recipe.lr}, ggcnn.stream_options()), recipe
    name = device_name(args.device)
    path = args.json or (os.path.join('out', 'table2', 'table2_tiny.json') if args.tiny else
                         os.path.join('benchmarks', 'results',
                                      f"table2_{name.split(' (')[0].replace(' ', '_')}.json"))
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    log = open(args.log or os.path.splitext(path)[0] + '.log', 'w')
    started = time.perf_counter()
    result = {'device': name, 'commit': commit(), 'recipe': recipe.name, 'sizes': size,
              'phases_s': {}, 'curve': [], 'runs': [], 'stopped_at_step': None}

    def say(line):
        print(line, flush=True)
        log.write(line + '\n')
        log.flush()

    def save():
        result['elapsed_s'] = time.perf_counter() - started
        with open(path, 'w') as handle:
            json.dump(result, handle, indent=2)

    held_out = [family_split(run)[1] for run in range(RUNS)]
    say(f"Table II, recipe {recipe.name}, device {name}, commit {result['commit'][:12]}")
    phase = time.perf_counter()
    train_pool, train_families, _ = generate_pool(
        'train', pool_size(size['train_images'], 39 / 49), recipe, args.workers)
    test_pool, test_families, _ = generate_pool(
        'test', pool_size(size['test_per_split'], 10 / 49, spare=False), recipe, args.workers)
    result['pool_hashes'] = [item_hash(train_pool, i) for i in range(3)]
    result['phases_s']['generation'] = time.perf_counter() - phase
    say(f"pools: {len(train_families)} training + {len(test_families)} held-out scenes in "
        f"{result['phases_s']['generation']:.1f} s; first hashes {result['pool_hashes']}")
    save()

    phase = time.perf_counter()
    device = torch.device(args.device)
    train_pool = {key: value.to(device) for key, value in train_pool.items()}
    chosen_train = [split_indices(train_families, run, size['train_images'], False).to(device)
                    for run in range(RUNS)]
    chosen_test = [split_indices(test_families, run, size['test_per_split'], True) for run in range(RUNS)]
    five = FiveModels(device, seeds=range(RUNS))
    optimiser = torch.optim.Adam(list(five.params.values()), lr=recipe.lr)
    steps = size['epochs'] * size['batches_per_epoch']
    assert size['batches_per_epoch'] * recipe.batch_size <= size['train_images']
    curve_every = max(1, steps // size['curve_points'])
    generator = torch.Generator(device=device).manual_seed(0)
    losses = torch.zeros(RUNS, device=device)
    # Spawned, not forked: a child forked from a process whose OpenMP threads have run can
    # hang in its first parallel region.
    workers = multiprocessing.get_context('spawn').Pool(args.workers, initializer=torch.set_num_threads,
                                                        initargs=(1,))
    batch = recipe.batch_size
    for step in range(1, steps + 1):
        if (step - 1) % size['batches_per_epoch'] == 0:   # each epoch: a fresh order per split
            order = torch.stack([c[torch.randperm(len(c), device=device, generator=generator)]
                                 [:size['batches_per_epoch'] * batch] for c in chosen_train])
        first = ((step - 1) % size['batches_per_epoch']) * batch
        picks = order[:, first:first + batch]
        x = train_pool['x'][picks]
        targets = [train_pool[key][picks] for key in TARGET_MAPS]
        loss, per_model = five.loss(x, targets)
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        losses += per_model
        over_budget = args.budget_s is not None and time.perf_counter() - started > args.budget_s
        if step % curve_every == 0 or step == steps or over_budget:
            counts = score(five, test_pool, chosen_test, device, size['curve_samples'], workers, 4 * args.workers)
            mean_loss = (losses / curve_every).tolist()
            losses.zero_()
            result['curve'].append({'steps': step, 'loss': mean_loss,
                                    'success': [c / t if t else 0.0 for c, t in counts]})
            say(f"step {step}: held-out success on {size['curve_samples']} scenes a split " +
                ", ".join(f"{100 * c / t:.1f}%" if t else '-' for c, t in counts))
            save()
        if over_budget:
            result['stopped_at_step'] = step
            say(f"budget of {args.budget_s:.0f} s reached at step {step} of {steps}: scoring that model")
            break
    result['phases_s']['training'] = time.perf_counter() - phase

    phase = time.perf_counter()
    counts = score(five, test_pool, chosen_test, device, size['test_per_split'], workers, 4 * args.workers)
    workers.close()
    result['phases_s']['scoring'] = time.perf_counter() - phase
    say(f"{'run':>3}  {'ours':>18}  {'paper':>18}  held-out families")
    for run in range(RUNS):
        correct, total = counts[run]
        paper = PAPER_TABLE[run]
        result['runs'].append({'run': run + 1, 'correct': correct, 'total': total,
                               'percent': 100 * correct / total if total else 0.0,
                               'test_families': held_out[run],
                               'paper': {'correct': paper[1], 'total': paper[2]}})
        say(f"{run + 1:>3}  {correct:>7}/{total:<5} {100 * correct / max(1, total):5.1f}%  "
            f"{paper[1]:>7}/{paper[2]:<5} {100 * paper[1] / paper[2]:5.1f}%  {held_out[run]}")
    average = sum(r['percent'] for r in result['runs']) / RUNS
    result['average_percent'] = average
    say(f"average  {average:5.1f}%  (paper {PAPER_AVERAGE}%); phases " +
        ", ".join(f"{k} {v:.0f} s" for k, v in result['phases_s'].items()))
    save()
    say(f"wrote {path}")
    log.close()
    return result


if __name__ == '__main__':
    sys.exit(0 if main() else 1)
