"""Train GG-CNN on generated rc_visard SGM data (``python -m torch_data.train``).

Paper defaults (Morrison et al. via the paper's section IV-A): Adam lr 1e-3, batch 8, 30 epochs
of 1000 batches, GG-CNN's summed MSE loss, no zoom/rotation augmentation, depth normalised over
non-zero pixels. After every epoch the IoU success rate is measured on a fixed held-out set
(split='test': held-out families and seeds, ``--val-samples`` long). Writes per-epoch
checkpoints, ``history.json`` and ``curves.png`` to ``--out``.
"""

import argparse
import json
import os
import time

import torch
from torch.utils.data import DataLoader
from tqdm import tqdm

from .evaluation import evaluate_iou
from .folders import collate_grasps
from .models import GGCNN


def make_loader(dataset, batch_size, workers, shuffle=False):
    """DataLoader for stream (iterable) or folder (map-style) datasets."""
    iterable = isinstance(dataset, torch.utils.data.IterableDataset)
    return DataLoader(dataset, batch_size=batch_size, num_workers=workers,
                      shuffle=shuffle and not iterable, collate_fn=collate_grasps,
                      pin_memory=torch.cuda.is_available(), persistent_workers=workers > 0)


def _batches(loader):
    """Endless batches: restarts a finite loader when it runs out."""
    while True:
        empty = True
        for batch in loader:
            empty = False
            yield batch
        if empty:
            raise ValueError("the training dataset yielded no batch")


def save_curves(history, path):
    """PNG of the training loss per epoch and the held-out IoU success rate."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    figure, (loss_axis, iou_axis) = plt.subplots(1, 2, figsize=(10, 4))
    epochs = [entry['epoch'] for entry in history]
    loss_axis.plot(epochs, [entry['loss'] for entry in history], marker='o')
    loss_axis.set(xlabel='epoch', ylabel='mean training loss', yscale='log', title='GG-CNN loss')
    iou_axis.plot(epochs, [100 * entry['iou_success'] for entry in history], marker='o')
    iou_axis.set(xlabel='epoch', ylabel='IoU success [%]', ylim=(0, 100),
                 title='held-out IoU success')
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def train(model, train_loader, val_loader, *, epochs=30, batches_per_epoch=1000, steps=None,
          lr=1e-3, device='cpu', out_dir=None, progress=True):
    """Train ``model`` and validate after every epoch. ``steps`` caps the total batch count.

    Returns a dict with 'history' (per epoch: loss, iou_success, correct, total), 'samples',
    'train_seconds' and 'samples_per_second' (training steps only, validation excluded).
    """
    # channels_last halves the step time of GG-CNN's large-kernel (transposed)
    # convolutions on CPU (oneDNN), the same arithmetic in another memory layout.
    model.to(device, memory_format=torch.channels_last)
    optimiser = torch.optim.Adam(model.parameters(), lr=lr)
    batches = _batches(train_loader)
    history, samples, train_seconds, step, best = [], 0, 0.0, 0, -1.0
    if out_dir:
        os.makedirs(out_dir, exist_ok=True)
    for epoch in range(epochs):
        if steps is not None and step >= steps:
            break
        count = batches_per_epoch if steps is None else min(batches_per_epoch, steps - step)
        model.train()
        loss_sum = 0.0
        started = time.perf_counter()
        bar = tqdm(range(count), desc=f"epoch {epoch}", disable=not progress, leave=False)
        for _ in bar:
            batch = next(batches)
            x = batch['x'].to(device, non_blocking=True, memory_format=torch.channels_last)
            targets = [batch[k].to(device, non_blocking=True)
                       for k in ('pos', 'cos', 'sin', 'width')]
            loss, _, _ = model.compute_loss(x, targets)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            loss_sum += loss.item()
            samples += x.shape[0]
            step += 1
            bar.set_postfix(loss=f"{loss.item():.4f}")
        train_seconds += time.perf_counter() - started
        correct, total = evaluate_iou(model, val_loader, device)
        success = correct / total if total else 0.0
        entry = {'epoch': epoch, 'loss': loss_sum / count, 'iou_success': success,
                 'correct': correct, 'total': total, 'steps': step}
        history.append(entry)
        if progress:
            tqdm.write(f"epoch {epoch}: loss {entry['loss']:.4f}, held-out IoU success "
                       f"{correct}/{total} = {100 * success:.1f}%")
        if out_dir:
            torch.save(model.state_dict(), os.path.join(
                out_dir, f"epoch_{epoch:02d}_iou_{success:.2f}_statedict.pt"))
            if success > best:
                best = success
                torch.save(model.state_dict(), os.path.join(out_dir, 'best_statedict.pt'))
    return {'history': history, 'samples': samples, 'train_seconds': train_seconds,
            'samples_per_second': samples / train_seconds if train_seconds else 0.0}


def build_parser():
    parser = argparse.ArgumentParser(prog='python -m torch_data.train', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    data = parser.add_argument_group('data')
    data.add_argument('--seed', type=int, default=0, help='base seed of the training stream')
    data.add_argument('--val-seed', type=int, default=1, help='seed of the held-out set')
    data.add_argument('--sensor', default='rc_visard65', choices=('rc_visard65', 'rc_visard160'))
    data.add_argument('--objects', type=int, nargs=2, default=(1, 1), metavar=('MIN', 'MAX'))
    data.add_argument('--crop', type=int, default=300, help='network input size (px)')
    data.add_argument('--crop-mode', default='center', choices=('center', 'random', 'objects'))
    data.add_argument('--bin', action='store_true', help='scenes in a load carrier')
    data.add_argument('--test-families', type=int, nargs='+', default=None,
                      help='held-out family ids (default: torch_data.family_split(0))')
    data.add_argument('--config', type=json.loads, default=None,
                      help='extra native generator config as JSON, e.g. \'{"width": 640}\'')
    data.add_argument('--val-samples', type=int, default=100,
                      help='size of the fixed held-out validation set')
    data.add_argument('--workers', type=int, default=2, help='DataLoader workers')
    optim = parser.add_argument_group('optimisation')
    optim.add_argument('--epochs', type=int, default=30)
    optim.add_argument('--batches-per-epoch', type=int, default=1000)
    optim.add_argument('--steps', type=int, default=None, help='stop after this many batches')
    optim.add_argument('--batch-size', type=int, default=8)
    optim.add_argument('--lr', type=float, default=1e-3)
    optim.add_argument('--torch-seed', type=int, default=0, help='seed of the weight init')
    parser.add_argument('--device', default=None, help='default: cuda if available, else cpu')
    parser.add_argument('--out', default='out/train', help='checkpoint/plot directory')
    parser.add_argument('--no-progress', action='store_true', help='hide the tqdm bars')
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    for name in ('epochs', 'batches_per_epoch', 'batch_size', 'val_samples'):
        if getattr(args, name) < 1:
            raise SystemExit(f"--{name.replace('_', '-')} must be >= 1")
    if args.workers < 0:
        raise SystemExit("--workers must be >= 0")
    if args.steps is not None and args.steps < 1:
        raise SystemExit("--steps must be >= 1")
    from .dataset import RcStreamDataset
    common = dict(sensor=args.sensor, objects=tuple(args.objects), crop=args.crop,
                  crop_mode=args.crop_mode, bin=args.bin, test_families=args.test_families,
                  config=args.config)
    train_set = RcStreamDataset(args.seed, split='train', **common)
    val_set = RcStreamDataset(args.val_seed, split='test', length=args.val_samples, **common)
    device = args.device or ('cuda' if torch.cuda.is_available() else 'cpu')
    torch.manual_seed(args.torch_seed)
    model = GGCNN()
    print(f"training on {device}\n{train_set}\nvalidation: {args.val_samples} held-out samples")
    result = train(model, make_loader(train_set, args.batch_size, args.workers),
                   make_loader(val_set, args.batch_size, min(args.workers, 1)),
                   epochs=args.epochs, batches_per_epoch=args.batches_per_epoch,
                   steps=args.steps, lr=args.lr, device=device, out_dir=args.out,
                   progress=not args.no_progress)
    history = result['history']
    torch.save(model.state_dict(), os.path.join(args.out, 'final_statedict.pt'))
    with open(os.path.join(args.out, 'history.json'), 'w') as handle:
        json.dump({'args': vars(args), **result}, handle, indent=2)
    save_curves(history, os.path.join(args.out, 'curves.png'))
    final = history[-1]
    print(f"training throughput: {result['samples_per_second']:.1f} samples/s "
          f"({result['samples']} samples in {result['train_seconds']:.1f} s)")
    print(f"final held-out IoU success: {final['correct']}/{final['total']} = "
          f"{100 * final['iou_success']:.1f}%")
    return result


if __name__ == '__main__':
    main()
