"""DataLoader throughput of RcStreamDataset with 0, 1 and 2 workers, beside the GG-CNN training
step rate, and the peak RSS of every process (main, or each worker).

    .venv/bin/python benchmarks/bench_dataloader.py [--batches 10] [--json F]

Defaults are the paper's input (rc_visard65 640x480, 300x300 crop, batch 8). Samples/s of a
loader is measured after one warm-up batch (worker start-up excluded). A GPU trainer keeps up
when the loader's samples/s exceeds the training samples/s printed on the last line.
"""

import argparse
import json
import os
import resource
import time

import torch
from torch.utils.data import DataLoader

from torch_data.dataset import RcStreamDataset
from torch_data.models import GGCNN


def peak_rss_mib(pid):
    """VmHWM (peak resident set) of a live process, MiB."""
    with open(f'/proc/{pid}/status') as handle:
        for line in handle:
            if line.startswith('VmHWM:'):
                return int(line.split()[1]) / 1024
    raise RuntimeError(f"no VmHWM for pid {pid}")


def private_mib(pid):
    """Memory private to a process (USS: Private_Clean + Private_Dirty), MiB. A
    worker's RSS also counts the pages it shares with the main process, such as
    the ~0.5 GB of torch's CUDA libraries that the PyPI wheel maps at import;
    USS is what each extra worker really costs."""
    total = 0
    with open(f'/proc/{pid}/smaps_rollup') as handle:
        for line in handle:
            if line.startswith(('Private_Clean:', 'Private_Dirty:')):
                total += int(line.split()[1])
    return total / 1024


def loader_rate(dataset, workers, batch_size, batches):
    loader = DataLoader(dataset, batch_size=batch_size, num_workers=workers)
    iterator = iter(loader)
    next(iterator)                                  # warm-up: worker start, first scene
    started = time.perf_counter()
    for _ in range(batches):
        next(iterator)
    seconds = time.perf_counter() - started
    if workers:
        rss = [peak_rss_mib(w.pid) for w in iterator._workers]
        uss = [private_mib(w.pid) for w in iterator._workers]
    else:
        rss = [resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024]
        uss = [private_mib(os.getpid())]
    del iterator
    return batch_size * batches / seconds, rss, uss


def training_rate(crop, batch_size, steps, device):
    model = GGCNN().to(device)
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-3)
    x = torch.randn(batch_size, 1, crop, crop, device=device)
    targets = [torch.rand(batch_size, 1, crop, crop, device=device) for _ in range(4)]

    def step():
        loss = model.compute_loss(x, targets)['loss']
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    step()
    if device == 'cuda':
        torch.cuda.synchronize()
    started = time.perf_counter()
    for _ in range(steps):
        step()
    if device == 'cuda':
        torch.cuda.synchronize()
    seconds = time.perf_counter() - started
    return steps / seconds, batch_size * steps / seconds


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--batches', type=int, default=10, help='timed batches per loader')
    parser.add_argument('--batch-size', type=int, default=8)
    parser.add_argument('--crop', type=int, default=300)
    parser.add_argument('--workers', type=int, nargs='+', default=[0, 1, 2])
    parser.add_argument('--config', type=json.loads, default=None,
                        help='native config as JSON (default: the rc_visard65 preset)')
    parser.add_argument('--train-steps', type=int, default=20)
    parser.add_argument('--device', default='cuda' if torch.cuda.is_available() else 'cpu')
    parser.add_argument('--json', help='also write the results here')
    args = parser.parse_args(argv)
    dataset = RcStreamDataset(0, crop=args.crop, config=args.config)
    results = {'loaders': [], 'cpu_count': os.cpu_count(), 'torch_threads':
               torch.get_num_threads()}
    print(f"{'workers':>7} {'samples/s':>10} {'peak RSS per process [MiB]':>28} "
          f"{'private (USS) [MiB]':>20}")
    for workers in args.workers:
        rate, rss, uss = loader_rate(dataset, workers, args.batch_size, args.batches)
        results['loaders'].append({'workers': workers, 'samples_per_s': rate,
                                   'peak_rss_mib': rss, 'private_mib': uss})
        print(f"{workers:>7} {rate:>10.2f} {', '.join(f'{r:.0f}' for r in rss):>28} "
              f"{', '.join(f'{u:.0f}' for u in uss):>20}")
    steps_per_s, samples_per_s = training_rate(args.crop, args.batch_size, args.train_steps,
                                               args.device)
    results['training'] = {'device': args.device, 'steps_per_s': steps_per_s,
                           'samples_per_s': samples_per_s}
    print(f"GG-CNN training on {args.device} ({args.crop}x{args.crop}, batch "
          f"{args.batch_size}, {torch.get_num_threads()} threads): {steps_per_s:.2f} steps/s = "
          f"{samples_per_s:.1f} samples/s")
    if args.json:
        with open(args.json, 'w') as handle:
            json.dump(results, handle, indent=2)
    return results


if __name__ == '__main__':
    main()
