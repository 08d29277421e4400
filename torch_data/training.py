"""The training loop: Adam on GG-CNN's summed MSE loss, validated on the held-out set,
checkpointed so that a stopped run resumes exactly where it was, on one process or under
torchrun (DistributedDataParallel; every rank trains on its own share of the data, rank 0
writes). ``torch_data.train`` is its command line."""

import os
import signal
import threading
import time

import torch
from torch.nn.parallel import DistributedDataParallel
from tqdm import tqdm

from .augment import random_dihedral
from .cache import endless_batches
from .checkpoint import (CHECKPOINT_FORMAT, atomic_save, checkpoint_path, restore_rng_states,
                         rng_states)
from .distributed import Placement, any_rank, gather_objects
from .evaluation import describe_misses, evaluate_held_out, precision_autocast
from .splits import hash64
from .targets import TARGET_MAPS

LR_SCHEDULES = ('constant', 'cosine')
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class TrainingInterrupted(Exception):
    """A run stopped by SIGINT/SIGTERM after its checkpoint at ``step`` was written."""

    def __init__(self, step, signum, path):
        super().__init__(f"stopped by signal {signum} at step {step}; checkpoint {path}")
        self.step, self.signum, self.path = step, signum, path


class _StopRequests:
    """SIGINT/SIGTERM noted, not acted on, while installed: the loop stops at the end of the
    step it is in (never inside an optimiser step) and writes its checkpoint first."""

    def __init__(self):
        self.signum, self._previous = None, {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for signum in STOP_SIGNALS:
                self._previous[signum] = signal.signal(signum, self._note)
        return self

    def _note(self, signum, frame):
        self.signum = signum

    def __exit__(self, *exc):
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)


def _misses(entry):
    """The progress line's tail: how the detections miss."""
    misses = describe_misses(entry)
    return f"; detections vs nearest ground truth: {misses}" if misses else ''


def _augmentation_seed(seed, rank):
    # Rank 0 keeps the run's seed, so a 1-process run draws what it always drew.
    return seed if rank == 0 else hash64(b'sgmgrasp.augment', seed, rank) & (2 ** 63 - 1)


def train(model, train_batches, val_loader, *, epochs=30, batches_per_epoch=1000, steps=None,
          lr=1e-3, device='cpu', out_dir=None, progress=True, eval_every=None,
          precision='fp32', keep=0, positive_weight=1.0, width_weight=1.0,
          balance_crops=False, augment=False, lr_schedule='constant', seed=0,
          checkpoint_every=None, identity=None, resume=None, placement=None,
          generation_seconds=0.0):
    """Train ``model``, validating every ``eval_every`` steps (default: every epoch) and after
    the last step.

    ``train_batches`` is a DataLoader (read endlessly, restarted when it runs out) or, for runs
    that resume, a function of the first step that returns the batches from that step on.
    ``steps`` caps the total batch count. ``positive_weight``, ``width_weight`` and
    ``balance_crops`` weigh the loss (``GGCNN.compute_loss``); ``augment`` transforms each
    training crop by one of the square's eight symmetries drawn from ``seed``
    (``torch_data.augment``); ``lr_schedule`` 'constant' keeps Adam's rate (GG-CNN), 'cosine'
    lowers it to zero over the steps.

    Checkpoints (``torch_data.checkpoint``): with ``out_dir``, every ``checkpoint_every`` steps,
    after the last step and on SIGINT/SIGTERM (then TrainingInterrupted is raised once it is
    written), holding ``identity``; ``resume`` is a loaded checkpoint to continue from, its
    identity already checked. ``placement`` (``torch_data.distributed``) trains under torchrun:
    the model is wrapped in DistributedDataParallel, each rank reads its own batches and
    held-out share, the held-out figures are those of the union, and rank 0 alone writes.

    Returns a dict with 'history' (per validation: steps, epoch, mean training loss since the
    last one, iou_success, correct, total, the quality maxima), 'final' (the last validation,
    with ``keep`` samples for a picture), 'samples', 'train_seconds', 'eval_seconds',
    'samples_per_second' (training steps only, validation excluded), 'wall_seconds' (over every
    sitting of the run, generation included) and 'sittings'.
    """
    placement = placement or Placement(device=device)
    total_steps = epochs * batches_per_epoch if steps is None else min(steps,
                                                                       epochs * batches_per_epoch)
    if total_steps < 1:
        raise ValueError(f"a run needs at least one step, got steps={steps}, epochs={epochs}, "
                         f"batches_per_epoch={batches_per_epoch}")
    if lr_schedule not in LR_SCHEDULES:
        raise ValueError(f"lr_schedule must be one of {LR_SCHEDULES}, got {lr_schedule!r}")
    # channels_last halves the step time of GG-CNN's large-kernel (transposed)
    # convolutions on CPU (oneDNN), the same arithmetic in another memory layout.
    model.to(device, memory_format=torch.channels_last)
    optimiser = torch.optim.Adam(model.parameters(), lr=lr)
    scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, total_steps) \
        if lr_schedule == 'cosine' else None
    augmentation = torch.Generator().manual_seed(_augmentation_seed(seed, placement.rank))
    eval_every = eval_every or batches_per_epoch
    counters = {'samples': 0, 'train_seconds': 0.0, 'eval_seconds': 0.0, 'loss_sum': 0.0,
                'loss_count': 0, 'wall_seconds': 0.0, 'sittings': 1}
    history, step = [], 0
    if resume is not None:
        model.load_state_dict(resume['model'])
        optimiser.load_state_dict(resume['optimiser'])
        if scheduler:
            scheduler.load_state_dict(resume['scheduler'])
        step, history = resume['step'], list(resume['history'])
        counters.update(resume['counters'], sittings=resume['counters']['sittings'] + 1)
        restore_rng_states(resume['rng'][placement.rank], augmentation)
    counters['wall_seconds'] += generation_seconds
    sitting_started = time.perf_counter()
    net = DistributedDataParallel(model) if placement.distributed else model
    writes = out_dir is not None and placement.is_main
    if writes:
        os.makedirs(out_dir, exist_ok=True)

    def save_checkpoint():
        states = gather_objects(rng_states(augmentation), placement)
        if not writes:
            return
        elapsed = time.perf_counter() - sitting_started
        atomic_save({'format': CHECKPOINT_FORMAT, 'identity': identity, 'step': step,
                     'model': model.state_dict(), 'optimiser': optimiser.state_dict(),
                     'scheduler': scheduler.state_dict() if scheduler else None,
                     'history': history, 'rng': states,
                     'counters': dict(counters,
                                      wall_seconds=counters['wall_seconds'] + elapsed)},
                    checkpoint_path(out_dir))

    if step >= total_steps:       # a finished run, resumed: its final figures again
        result = evaluate_held_out(model, val_loader, device, precision, keep,
                                   gather=_gatherer(placement))
        return _result(history, result, counters, time.perf_counter() - sitting_started)
    if step > 0 and not callable(train_batches):
        raise ValueError("resuming needs train_batches as a function of the first step")
    batches = train_batches(step) if callable(train_batches) else endless_batches(train_batches)
    model.train()
    bar = tqdm(range(step + 1, total_steps + 1), desc='training', unit='step', initial=step,
               total=total_steps, disable=not progress, leave=False)
    started = time.perf_counter()
    result = None
    with _StopRequests() as stop:
        for step in bar:
            batch = next(batches)
            x, targets = batch['x'], [batch[k] for k in TARGET_MAPS]
            if augment:
                x, targets = random_dihedral(x, targets, augmentation)
            x = x.to(device, non_blocking=True, memory_format=torch.channels_last)
            targets = [target.to(device, non_blocking=True) for target in targets]
            with precision_autocast(device, precision):
                loss = model.loss_of(net(x), targets, positive_weight, width_weight,
                                     balance_crops)['loss']
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            if scheduler:
                scheduler.step()
            counters['loss_sum'] += loss.item()
            counters['loss_count'] += 1
            counters['samples'] += x.shape[0] * placement.world_size
            bar.set_postfix(loss=f"{loss.item():.4f}")
            if step % eval_every == 0 or step == total_steps:
                counters['train_seconds'] += time.perf_counter() - started
                evaluated = time.perf_counter()
                result = evaluate_held_out(model, val_loader, device, precision,
                                           keep if step == total_steps else 0,
                                           gather=_gatherer(placement))
                counters['eval_seconds'] += time.perf_counter() - evaluated
                entry = _history_entry(step, batches_per_epoch, counters, result)
                history.append(entry)
                counters['loss_sum'], counters['loss_count'] = 0.0, 0
                if placement.is_main:
                    # Printed with or without the bars: a run logged to a file shows its learning.
                    tqdm.write(_progress_line(entry))
                if writes and step % batches_per_epoch == 0:
                    torch.save(model.state_dict(), os.path.join(
                        out_dir, f"epoch_{entry['epoch']:02d}_statedict.pt"))
                started = time.perf_counter()
            stopping = any_rank(stop.signum is not None, placement)
            if out_dir and (stopping or step == total_steps or
                            (checkpoint_every and step % checkpoint_every == 0)):
                counters['train_seconds'] += time.perf_counter() - started
                save_checkpoint()
                started = time.perf_counter()
            if stopping:
                bar.close()
                raise TrainingInterrupted(step, stop.signum or signal.SIGTERM,
                                          checkpoint_path(out_dir) if out_dir else None)
    bar.close()
    counters['train_seconds'] += time.perf_counter() - started
    return _result(history, result, counters, time.perf_counter() - sitting_started)


def _gatherer(placement):
    return (lambda records: gather_objects(records, placement)) if placement.distributed \
        else None


def _history_entry(step, batches_per_epoch, counters, result):
    return {'steps': step, 'epoch': (step - 1) // batches_per_epoch,
            'loss': counters['loss_sum'] / max(counters['loss_count'], 1),
            'train_seconds': counters['train_seconds'],
            **{k: v for k, v in result.items() if k != 'samples'}}


def _progress_line(entry):
    return (f"step {entry['steps']}: loss {entry['loss']:.4f}, held-out IoU success "
            f"{entry['correct']}/{entry['total']} = {100 * entry['iou_success']:.1f}%, max "
            f"quality on labels {entry['q_max_positive']:.2f}, elsewhere "
            f"{entry['q_max_elsewhere']:.2f}{_misses(entry)}")


def _result(history, final, counters, elapsed):
    train_seconds = counters['train_seconds']
    return {'history': history, 'final': final, 'samples': counters['samples'],
            'train_seconds': train_seconds, 'eval_seconds': counters['eval_seconds'],
            'samples_per_second': counters['samples'] / train_seconds if train_seconds else 0.0,
            'wall_seconds': counters['wall_seconds'] + elapsed,
            'sittings': counters['sittings']}
