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
"""

import argparse
import json
import os
import time

import torch
from tqdm import tqdm

from .augment import random_dihedral
from .cache import CachedSamples, endless_batches, make_loader
from .dataset import MAX_ZOOM
from .evaluation import describe_misses, evaluate_held_out, precision_autocast
from .outside import OUTSIDE_SETS, format_outside, score_outside
from .plots import save_curves, save_predictions
from .recipes import RECIPES
from .targets import TARGET_MAPS

LR_SCHEDULES = ('constant', 'cosine')


def _misses(entry):
    """The progress line's tail: how the detections miss."""
    misses = describe_misses(entry)
    return f"; detections vs nearest ground truth: {misses}" if misses else ''


def train(model, train_loader, val_loader, *, epochs=30, batches_per_epoch=1000, steps=None,
          lr=1e-3, device='cpu', out_dir=None, progress=True, eval_every=None,
          precision='fp32', keep=0, positive_weight=1.0, width_weight=1.0,
          balance_crops=False, augment=False, lr_schedule='constant', seed=0):
    """Train ``model``, validating every ``eval_every`` steps (default: every epoch) and after
    the last step.

    ``steps`` caps the total batch count. ``positive_weight``, ``width_weight`` and
    ``balance_crops`` weigh the loss (``GGCNN.compute_loss``); ``augment`` transforms each
    training crop by one of the square's eight symmetries drawn from ``seed``
    (``torch_data.augment``); ``lr_schedule`` 'constant' keeps Adam's rate (GG-CNN), 'cosine'
    lowers it to zero over the steps. Returns a dict with 'history' (per validation: steps,
    epoch, mean training loss since the last one, iou_success, correct, total, the quality
    maxima), 'final' (the last validation, with ``keep`` samples for a picture), 'samples',
    'train_seconds', 'eval_seconds' and 'samples_per_second' (training steps only, validation
    excluded).
    """
    # channels_last halves the step time of GG-CNN's large-kernel (transposed)
    # convolutions on CPU (oneDNN), the same arithmetic in another memory layout.
    model.to(device, memory_format=torch.channels_last)
    optimiser = torch.optim.Adam(model.parameters(), lr=lr)
    total_steps = epochs * batches_per_epoch if steps is None else min(steps,
                                                                       epochs * batches_per_epoch)
    if lr_schedule not in LR_SCHEDULES:
        raise ValueError(f"lr_schedule must be one of {LR_SCHEDULES}, got {lr_schedule!r}")
    scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, total_steps) \
        if lr_schedule == 'cosine' else None
    augmentation = torch.Generator().manual_seed(seed)
    eval_every = eval_every or batches_per_epoch
    batches = endless_batches(train_loader)
    history, samples, train_seconds, eval_seconds = [], 0, 0.0, 0.0
    if out_dir:
        os.makedirs(out_dir, exist_ok=True)
    model.train()
    loss_sum, loss_count = 0.0, 0
    bar = tqdm(range(1, total_steps + 1), desc='training', unit='step', disable=not progress,
               leave=False)
    started = time.perf_counter()
    for step in bar:
        batch = next(batches)
        x, targets = batch['x'], [batch[k] for k in TARGET_MAPS]
        if augment:
            x, targets = random_dihedral(x, targets, augmentation)
        x = x.to(device, non_blocking=True, memory_format=torch.channels_last)
        targets = [target.to(device, non_blocking=True) for target in targets]
        with precision_autocast(device, precision):
            loss = model.compute_loss(x, targets, positive_weight, width_weight=width_weight,
                                      balance_crops=balance_crops)['loss']
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        if scheduler:
            scheduler.step()
        loss_sum += loss.item()
        loss_count += 1
        samples += x.shape[0]
        bar.set_postfix(loss=f"{loss.item():.4f}")
        if step % eval_every == 0 or step == total_steps:
            train_seconds += time.perf_counter() - started
            evaluated = time.perf_counter()
            result = evaluate_held_out(model, val_loader, device, precision,
                                       keep if step == total_steps else 0)
            eval_seconds += time.perf_counter() - evaluated
            entry = {'steps': step, 'epoch': (step - 1) // batches_per_epoch,
                     'loss': loss_sum / loss_count, 'train_seconds': train_seconds,
                     **{k: v for k, v in result.items() if k != 'samples'}}
            history.append(entry)
            loss_sum, loss_count = 0.0, 0
            # Printed with or without the bars: a run logged to a file shows its learning.
            tqdm.write(f"step {step}: loss {entry['loss']:.4f}, held-out IoU success "
                       f"{entry['correct']}/{entry['total']} = "
                       f"{100 * entry['iou_success']:.1f}%, max quality on labels "
                       f"{entry['q_max_positive']:.2f}, elsewhere "
                       f"{entry['q_max_elsewhere']:.2f}{_misses(entry)}")
            if out_dir and step % batches_per_epoch == 0:
                torch.save(model.state_dict(), os.path.join(
                    out_dir, f"epoch_{entry['epoch']:02d}_statedict.pt"))
            started = time.perf_counter()
    bar.close()
    train_seconds += time.perf_counter() - started
    return {'history': history, 'final': result, 'samples': samples,
            'train_seconds': train_seconds,
            'eval_seconds': eval_seconds,
            'samples_per_second': samples / train_seconds if train_seconds else 0.0}


def build_parser():
    parser = argparse.ArgumentParser(prog='python -m torch_data.train', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--recipe', default='cpu', choices=sorted(RECIPES),
                        help='training recipe (torch_data.recipes); options below override it')
    data = parser.add_argument_group('data')
    data.add_argument('--seed', type=int, default=0, help='base seed of the training stream')
    data.add_argument('--val-seed', type=int, default=1, help='seed of the held-out set')
    data.add_argument('--sensor', default='rc_visard65', choices=('rc_visard65', 'rc_visard160'))
    data.add_argument('--objects', type=int, nargs=2, default=(1, 1), metavar=('MIN', 'MAX'))
    data.add_argument('--crop', type=int, default=None, help='network input size (px)')
    data.add_argument('--crop-mode', default='center', choices=('center', 'random', 'objects'))
    data.add_argument('--bin', action='store_true', help='scenes in a load carrier')
    data.add_argument('--test-families', type=int, nargs='+', default=None,
                      help='held-out family ids (default: torch_data.family_split(0))')
    data.add_argument('--config', type=json.loads, default=None,
                      help='extra native generator config as JSON, e.g. \'{"width": 640}\'')
    data.add_argument('--cache', type=int, default=None,
                      help='generate this many training samples once and reuse them '
                           '(0: a fresh sample per item)')
    data.add_argument('--quality-floor', type=float, default=None,
                      help='quality target of the worst-ranked training rectangle, the best '
                           'being 1 (1: GG-CNN\'s binary map)')
    data.add_argument('--random-fraction', type=float, default=None,
                      help='share of training objects that are random objects (unions of '
                           'random convex pieces); the rest are the training families')
    data.add_argument('--zoom', type=float, nargs=2, default=None, metavar=('MIN', 'MAX'),
                      help='each training crop zoomed by a factor drawn from [MIN, MAX] (a '
                           'change of focal length; 1 1: none)')
    data.add_argument('--outside-scenes', type=int, default=0,
                      help='after training, score the model on this many scenes of each '
                           'outside-shape set (torch_data.outside); 0 = skip')
    data.add_argument('--val-samples', type=int, default=200,
                      help='size of the fixed held-out validation set')
    data.add_argument('--workers', type=int, default=2, help='DataLoader workers')
    optim = parser.add_argument_group('optimisation')
    optim.add_argument('--epochs', type=int, default=30)
    optim.add_argument('--batches-per-epoch', type=int, default=1000)
    optim.add_argument('--steps', type=int, default=None, help='stop after this many batches')
    optim.add_argument('--eval-every', type=int, default=None,
                       help='validate every N steps (default: every epoch)')
    optim.add_argument('--batch-size', type=int, default=None)
    optim.add_argument('--lr', type=float, default=None)
    optim.add_argument('--positive-weight', type=float, default=None,
                       help='loss weight of labelled pixels (1: GG-CNN\'s loss)')
    optim.add_argument('--width-weight', type=float, default=None,
                       help='loss weight of the width term (1: GG-CNN\'s loss)')
    optim.add_argument('--balance-crops', action=argparse.BooleanOptionalAction, default=None,
                       help='every crop\'s labels weigh the same in the loss (GG-CNN: per pixel)')
    optim.add_argument('--augment', action=argparse.BooleanOptionalAction, default=None,
                       help='train on random symmetries of each crop (the paper: none)')
    optim.add_argument('--lr-schedule', choices=LR_SCHEDULES, default=None,
                       help='learning rate over the run (GG-CNN: constant)')
    optim.add_argument('--precision', default='fp32', choices=('fp32', 'bf16'),
                       help='bf16: torch.autocast (fast only on CPUs with AMX or AVX512-BF16)')
    optim.add_argument('--threads', type=int, default=None,
                       help='torch threads (default: all cores while nothing else runs, else '
                            'the cores the DataLoader workers leave)')
    optim.add_argument('--torch-seed', type=int, default=0, help='seed of the weight init')
    parser.add_argument('--device', default=None, help='default: cuda if available, else cpu')
    parser.add_argument('--out', default='out/train', help='checkpoint/plot directory')
    parser.add_argument('--no-progress', action='store_true', help='hide the tqdm bars')
    return parser


def resolve_recipe(args):
    """The recipe named by --recipe with the options given explicitly applied."""
    overrides = {name: getattr(args, name) for name in ('crop', 'cache', 'batch_size', 'lr',
                                                       'positive_weight', 'width_weight',
                                                       'balance_crops', 'augment', 'lr_schedule',
                                                       'quality_floor', 'random_fraction', 'zoom')
                 if getattr(args, name) is not None}
    recipe = RECIPES[args.recipe].with_changes(**overrides)
    if recipe.cache < 0:
        raise SystemExit("--cache must be >= 0")
    if not 0.0 < recipe.quality_floor <= 1.0:
        raise SystemExit(f"--quality-floor must lie in (0, 1], got {recipe.quality_floor}")
    if not 0.0 <= recipe.random_fraction <= 1.0:
        raise SystemExit(f"--random-fraction must lie in [0, 1], got {recipe.random_fraction}")
    recipe = recipe.with_changes(zoom=tuple(recipe.zoom))
    if not 0.0 < recipe.zoom[0] <= recipe.zoom[1] <= MAX_ZOOM:
        raise SystemExit(f"--zoom must be MIN MAX with 0 < MIN <= MAX <= {MAX_ZOOM:g}, "
                         f"got {recipe.zoom}")
    return recipe


def run(args):
    """The main job's three stages; returns the result dict written to history.json."""
    from .dataset import RcStreamDataset
    recipe = resolve_recipe(args)
    device = args.device or ('cuda' if torch.cuda.is_available() else 'cpu')
    cores = os.cpu_count() or 1
    common = dict(sensor=args.sensor, objects=tuple(args.objects), crop=recipe.crop,
                  crop_mode=args.crop_mode, bin=args.bin, test_families=args.test_families)
    extra = args.config or {}
    train_set = RcStreamDataset(args.seed, split='train', **recipe.stream_options(), **common,
                                config={**recipe.native_config(training=True), **extra})
    val_set = RcStreamDataset(args.val_seed, split='test', **common,
                              config={**recipe.native_config(training=False), **extra})
    print(f"recipe {recipe.name}: {recipe}\ntraining on {device}\n{train_set}")
    progress = not args.no_progress
    timings = {}

    torch.set_num_threads(max(1, args.threads or cores))
    held_out = CachedSamples(val_set, args.val_samples, args.workers, 'held-out set', progress)
    generation = held_out.seconds
    cached_training = 0  # a streamed recipe generates its training samples while it trains
    if recipe.cache:
        cached = CachedSamples(train_set, recipe.cache, args.workers, 'training set', progress)
        generation += cached.seconds
        train_loader = make_loader(cached, recipe.batch_size, 0, shuffle=True, seed=args.seed)
        cached_training = len(cached)
    else:
        # Workers generate while the main process trains: leave them their cores.
        torch.set_num_threads(max(1, args.threads or cores - args.workers))
        train_loader = make_loader(train_set, recipe.batch_size, args.workers)
    timings['generation_s'] = generation
    val_loader = make_loader(held_out, 16, 0)

    torch.manual_seed(args.torch_seed)
    model = recipe.model()
    result = train(model, train_loader, val_loader, epochs=args.epochs,
                   batches_per_epoch=args.batches_per_epoch, steps=args.steps,
                   device=device, out_dir=args.out, progress=progress,
                   eval_every=args.eval_every, precision=args.precision, keep=12,
                   seed=args.seed, **recipe.training_options())
    timings['training_s'] = result['train_seconds']
    timings['evaluation_s'] = result['eval_seconds']
    history, final = result['history'], result.pop('final')
    torch.save(model.state_dict(), os.path.join(args.out, 'final_statedict.pt'))
    save_curves(history, os.path.join(args.out, 'curves.png'), f"recipe {recipe.name}")
    save_predictions(final.pop('samples'), os.path.join(args.out, 'predictions.png'))
    generated = len(held_out) + cached_training
    summary = {'recipe': recipe.name, 'final': final, 'timings': timings,
               'generated': {'held_out': len(held_out), 'training': cached_training},
               'generated_per_second': generated / generation if generation else 0.0,
               **result}
    print(f"stages: generation {timings['generation_s']:.1f} s ({len(held_out)} held-out + "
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
    args = build_parser().parse_args(argv)
    for name in ('epochs', 'batches_per_epoch', 'batch_size', 'val_samples', 'crop'):
        if getattr(args, name) is not None and getattr(args, name) < 1:
            raise SystemExit(f"--{name.replace('_', '-')} must be >= 1")
    if args.workers < 0:
        raise SystemExit("--workers must be >= 0")
    for name in ('steps', 'eval_every', 'threads'):
        if getattr(args, name) is not None and getattr(args, name) < 1:
            raise SystemExit(f"--{name.replace('_', '-')} must be >= 1")
    os.makedirs(args.out, exist_ok=True)
    return run(args)


if __name__ == '__main__':
    main()
