"""Train GG-CNN on generated rc_visard SGM data (``python -m torch_data.train``).

The run has three stages, each timed: generation (the fixed held-out set and, with a cached
recipe, the training samples, on ``--workers`` DataLoader workers), training (Adam on GG-CNN's
summed MSE loss, validated on the held-out set every ``--eval-every`` steps) and the final
evaluation. The held-out set is ``--val-samples`` scenes of the held-out families
(``family_split(0)`` unless ``--test-families``) from ``--val-seed``, annotated with the paper's
label density and scored with GG-CNN's IoU rule; the final figure is the model after the last
step, never a checkpoint picked on the held-out set.

``--recipe`` picks the training recipe (``torch_data.recipes``: ``paper`` is the paper's section
IV-A, ``cpu`` the 2-core recipe of ``make run``); options given explicitly override it. Writes
``history.json``, ``curves.png`` (loss, held-out success and the quality map's maximum on and off
the labels against steps), ``predictions.png`` (held-out crops: predicted and ground-truth
rectangles, quality map) and the final state dict to ``--out``.

A run survives being stopped: ``--out``/checkpoint.pt is written every ``--checkpoint-every``
steps, after the last and on SIGINT/SIGTERM, atomically; the same command again continues the
run (``--resume`` insists on a checkpoint, ``--fresh`` ignores it) and ends with the parameters
an uninterrupted run would have. A checkpoint of another recipe, config, schedule or generated
data is refused with the differences named. The cached training set is not stored: it is
generated again from its seed, and its hash must match the checkpoint's.

``torchrun --nproc_per_node N -m torch_data.train ...`` trains with DistributedDataParallel
(gloo on CPU, nccl on CUDA): every rank generates and reads its own disjoint share of the
training and held-out sets, the held-out figures are those of the union, rank 0 writes.
Several machines: ``torchrun --nnodes M --nproc_per_node N --rdzv-backend c10d
--rdzv-endpoint HOST:PORT --rdzv-id RUN -m torch_data.train ...`` on each.
"""

import dataclasses
import json
import os
import sys

import torch
from torch.utils.data import DataLoader

from .cache import CachedSamples, make_loader
from .checkpoint import (CheckpointMismatch, check_identity, checkpoint_path, load_checkpoint)
from .distributed import gather_objects, init_from_environment, shutdown
from .evaluate import held_out_dataset
from .folders import collate_grasps
from .order import StepBatchSampler
from .outside import OUTSIDE_SETS, format_outside, score_outside
from .plots import save_curves, save_predictions
from .train_options import build_parser, resolve_precision, resolve_recipe
from .training import TrainingInterrupted, train

__all__ = ['train', 'run', 'main', 'build_parser', 'resolve_recipe']


# The RcStreamDataset fields that decide its items (a resumed run must share them).
DATASET_FIELDS = ('seed', 'split', 'sensor', 'objects', 'crop', 'crop_mode', 'output',
                  'test_families', 'families', 'bin', 'views_per_scene', 'max_grasps',
                  'require_grasps', 'best_last', 'quality_floor', 'zoom', 'sources',
                  'mesh_dirs', 'inputs', 'native_config')


def describe_dataset(dataset):
    """A dataset's defining fields, as plain data."""
    return {key: getattr(dataset, key) for key in DATASET_FIELDS}


def run_identity(args, recipe, precision, placement, train_set, val_set, pools):
    """What a checkpoint must share with the run that continues it (torch_data.checkpoint)."""
    import sgmgrasp
    return {'recipe': dataclasses.asdict(recipe), 'precision': precision,
            'training_set': describe_dataset(train_set), 'held_out_set': describe_dataset(val_set),
            'schedule': {name: getattr(args, name) for name in
                         ('epochs', 'batches_per_epoch', 'steps', 'eval_every', 'val_samples',
                          'torch_seed')},
            # A streamed run's batches depend on the worker count (torch_data.dataset resumed_at).
            'stream_workers': None if recipe.cache else args.workers,
            'world_size': placement.world_size, 'library_version': sgmgrasp.version(),
            'pool_hashes': pools}


def _existing_checkpoint(args):
    path = checkpoint_path(args.out)
    if args.fresh or not os.path.exists(path):
        if args.resume:
            raise SystemExit(f"--resume: {args.out} holds no checkpoint ({path})")
        return None
    return load_checkpoint(path)


def accept_data_change(resume, identity, reason):
    """The record of a resume on data whose hashes differ from the checkpoint's (and nothing
    else: every other field is still compared), made the checkpoint's own so the run goes on;
    [] where the hashes agree."""
    saved = resume['identity'].get('pool_hashes')
    if saved == identity['pool_hashes']:
        return []
    resume['identity'] = dict(resume['identity'], pool_hashes=identity['pool_hashes'])
    return [{'step': resume['step'], 'reason': reason, 'pool_hashes_before': saved,
             'pool_hashes_after': identity['pool_hashes']}]


def run(args):
    """The main job's three stages; returns the result dict written to history.json (on
    rank 0; the other ranks of a torchrun return None)."""
    from .dataset import RcStreamDataset
    recipe = resolve_recipe(args)
    placement = init_from_environment(args.device)
    device = placement.device
    precision = resolve_precision(args.precision, device)
    cores = os.cpu_count() or 1
    common = dict(sensor=args.sensor, objects=tuple(args.objects), crop_mode=args.crop_mode,
                  bin=args.bin, test_families=args.test_families)
    extra = args.config or {}
    train_set = RcStreamDataset(args.seed, split='train', crop=recipe.crop,
                                **recipe.stream_options(), **common,
                                config={**recipe.native_config(training=True), **extra})
    val_set = held_out_dataset(recipe, args.val_seed, **common, config=extra)
    main_rank = placement.is_main
    progress = not args.no_progress and main_rank
    if main_rank:
        print(f"recipe {recipe.name}: {recipe}\ntraining on {device} ({precision}"
              f"{f', {placement.world_size} ranks' if placement.distributed else ''})\n"
              f"{train_set}")
    resume = _existing_checkpoint(args)
    if resume is not None:
        # All but the data's hashes, before the minutes that generating the data takes.
        check_identity(checkpoint_path(args.out), dict(resume['identity'], pool_hashes=None),
                       run_identity(args, recipe, precision, placement, train_set, val_set,
                                    None))
    timings = {}

    # While workers generate, the main process only unpacks and hashes their items: with more
    # than one intra-op thread its small tensor ops spin idle threads on the workers' cores
    # (measured: 4x the main process's CPU time for the same items).
    torch.set_num_threads(1)
    # Under torchrun each rank generates and scores its own strided share of either set.
    held_out = CachedSamples(val_set, args.val_samples, args.workers, 'held-out set', progress)
    generation = held_out.seconds
    pools = {'held_out': held_out.pool_hash}
    cached_training = 0  # a streamed recipe generates its training samples while it trains
    if recipe.cache:
        cached = CachedSamples(train_set, recipe.cache, args.workers, 'training set', progress)
        generation += cached.seconds
        pools['training'] = cached.pool_hash
        cached_training = len(cached)
        torch.set_num_threads(max(1, args.threads or cores))

        def train_batches(step):
            sampler = StepBatchSampler(len(cached), recipe.batch_size, args.seed,
                                       placement.rank, step)
            return iter(DataLoader(cached, batch_sampler=sampler, collate_fn=collate_grasps))
    else:
        # Workers generate while the main process trains: leave them their cores.
        torch.set_num_threads(max(1, args.threads or cores - args.workers))

        def train_batches(step):
            return iter(make_loader(train_set.resumed_at(step, recipe.batch_size),
                                    recipe.batch_size, args.workers))
    timings['generation_s'] = generation
    val_loader = make_loader(held_out, 16, 0)
    identity = run_identity(args, recipe, precision, placement, train_set, val_set,
                            gather_objects(pools, placement))
    if resume is not None:
        identity['data_changes'] = list(resume['identity'].get('data_changes', ()))
        if args.accept_data_change:
            identity['data_changes'] += accept_data_change(resume, identity, args.accept_data_change)
        check_identity(checkpoint_path(args.out), resume['identity'], identity)
        if main_rank:
            print(f"resuming {checkpoint_path(args.out)} at step {resume['step']}")

    torch.manual_seed(args.torch_seed)
    model = recipe.model()
    result = train(model, train_batches, val_loader, epochs=args.epochs,
                   batches_per_epoch=args.batches_per_epoch, steps=args.steps,
                   device=device, out_dir=args.out, progress=progress,
                   eval_every=args.eval_every, precision=precision, keep=12,
                   seed=args.seed, checkpoint_every=args.checkpoint_every, identity=identity,
                   resume=resume, placement=placement, generation_seconds=generation,
                   **recipe.training_options())
    counts = gather_objects((len(held_out), cached_training), placement)
    if not main_rank:
        return None
    held_out_count, cached_training = (sum(column) for column in zip(*counts))
    timings['training_s'] = result['train_seconds']
    timings['evaluation_s'] = result['eval_seconds']
    history, final = result['history'], result.pop('final')
    torch.save(model.state_dict(), os.path.join(args.out, 'final_statedict.pt'))
    save_curves(history, os.path.join(args.out, 'curves.png'), f"recipe {recipe.name}")
    save_predictions(final.pop('samples'), os.path.join(args.out, 'predictions.png'))
    generated = held_out_count + cached_training
    summary = {'recipe': recipe.name, 'final': final, 'timings': timings,
               'generated': {'held_out': held_out_count, 'training': cached_training},
               'generated_per_second': generated / generation if generation else 0.0,
               'pool_hashes': identity['pool_hashes'], 'world_size': placement.world_size,
               **result}
    print(f"stages: generation {timings['generation_s']:.1f} s ({held_out_count} held-out + "
          f"{cached_training} training samples, "
          f"{summary['generated_per_second']:.1f} samples/s), training "
          f"{timings['training_s']:.1f} s, evaluation {timings['evaluation_s']:.1f} s")
    print(f"training throughput: {result['samples_per_second']:.1f} samples/s "
          f"({result['samples']} samples in {result['train_seconds']:.1f} s)")
    print(f"final held-out IoU success: {final['correct']}/{final['total']} = "
          f"{100 * final['iou_success']:.1f}%")
    if args.outside_scenes:
        summary['outside'] = score_outside(model, recipe, OUTSIDE_SETS, args.outside_scenes,
                                           args.val_seed, os.path.join(args.out, 'outside_meshes'),
                                           args.workers, device, progress)
        print("\n".join(format_outside(summary['outside'])))
    with open(os.path.join(args.out, 'history.json'), 'w') as handle:
        json.dump({'args': vars(args), **summary}, handle, indent=2)
    print(f"wrote {args.out}/curves.png, {args.out}/predictions.png")
    return summary


def main(argv=None):
    args = build_parser(__doc__).parse_args(argv)
    for name in ('epochs', 'batches_per_epoch', 'batch_size', 'val_samples', 'crop'):
        if getattr(args, name) is not None and getattr(args, name) < 1:
            raise SystemExit(f"--{name.replace('_', '-')} must be >= 1")
    if args.workers < 0:
        raise SystemExit("--workers must be >= 0")
    for name in ('steps', 'eval_every', 'threads', 'checkpoint_every'):
        if getattr(args, name) is not None and getattr(args, name) < 1:
            raise SystemExit(f"--{name.replace('_', '-')} must be >= 1")
    os.makedirs(args.out, exist_ok=True)
    try:
        return run(args)
    except CheckpointMismatch as error:
        raise SystemExit(str(error)) from None
    except TrainingInterrupted as stopped:
        print(f"stopped at step {stopped.step}: checkpoint {stopped.path} written; the same "
              f"command continues the run", file=sys.stderr)
        raise SystemExit(128 + int(stopped.signum)) from None
    finally:
        shutdown()


if __name__ == '__main__':
    main()
