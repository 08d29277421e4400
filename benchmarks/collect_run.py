"""A long training run's results as JSON, from its folder, finished or not.

Reads ``benchmarks/runs/NAME/checkpoint.pt`` (the curve so far, every count behind every %, the
counters and the run's identity) and, once the run has ended, its ``history.json`` (the final
figures and the outside-shape sets), and writes ``benchmarks/results/run_NAME.json`` with the
top-level keys ``recipe``, ``steps`` (done), ``steps_planned``, ``finished``, ``commit``,
``machine``, ``cpu``, ``wall_s``, ``curve`` and ``outside``, plus a plot of the curve
(``docs/run_NAME_curves.png``) once it has a point.

    .venv/bin/python benchmarks/collect_run.py NAME [NAME ...]
"""

import argparse
import json
import os
import platform
import subprocess
import sys

import torch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from benchmarks.machine import cpu_name  # noqa: E402
from torch_data.checkpoint import load_checkpoint  # noqa: E402
from torch_data.plots import save_curves  # noqa: E402

CURVE_KEYS = ('steps', 'epoch', 'loss', 'correct', 'total', 'iou_success', 'detected',
              'q_max_positive', 'q_max_elsewhere', 'centre_error_px', 'angle_error_deg',
              'opening_ratio', 'train_seconds')


def collect(name, runs=os.path.join(ROOT, 'benchmarks', 'runs'),
            results=os.path.join(ROOT, 'benchmarks', 'results'),
            plots=os.path.join(ROOT, 'docs')):
    folder = os.path.join(runs, name)
    state = load_checkpoint(os.path.join(folder, 'checkpoint.pt'))
    schedule = state['identity']['schedule']
    planned = schedule['epochs'] * schedule['batches_per_epoch'] if schedule['steps'] is None \
        else min(schedule['steps'], schedule['epochs'] * schedule['batches_per_epoch'])
    finished_path = os.path.join(folder, 'history.json')
    finished = state['step'] >= planned and os.path.exists(finished_path)
    summary = json.load(open(finished_path)) if finished else {}
    commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    result = {'recipe': state['identity']['recipe']['name'], 'steps': state['step'],
              'steps_planned': planned, 'finished': finished, 'commit': commit,
              'machine': platform.node(), 'cpu': cpu_name(),
              'wall_s': state['counters']['wall_seconds'],
              'train_s': state['counters']['train_seconds'],
              'eval_s': state['counters']['eval_seconds'],
              'sittings': state['counters']['sittings'],
              'recipe_fields': state['identity']['recipe'],
              'held_out': {'scenes': schedule['val_samples'],
                           'families': list(state['identity']['held_out_set']['families'])},
              'pool_hashes': state['identity']['pool_hashes'],
              'data_changes': state['identity'].get('data_changes', []),
              'curve': [{key: entry.get(key) for key in CURVE_KEYS}
                        for entry in state['history']],
              'outside': summary.get('outside')}
    os.makedirs(results, exist_ok=True)
    path = os.path.join(results, f'run_{name}.json')
    with open(path, 'w') as handle:
        json.dump(result, handle, indent=2, default=str)
    written = [path]
    if state['history']:
        plot = os.path.join(plots, f'run_{name}_curves.png')
        save_curves(state['history'], plot, f"{name}: recipe {result['recipe']}, "
                                            f"{state['step']} of {planned} steps")
        written.append(plot)
    return result, written


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('names', nargs='+', help='run folders under benchmarks/runs')
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    for name in args.names:
        result, written = collect(name)
        last = result['curve'][-1] if result['curve'] else None
        figure = (f"{last['correct']}/{last['total']} = {100 * last['iou_success']:.1f}% at "
                  f"step {last['steps']}") if last else 'no evaluation yet'
        print(f"{name}: step {result['steps']} of {result['steps_planned']}, {figure}; "
              f"wrote {', '.join(os.path.relpath(p, ROOT) for p in written)}")


if __name__ == '__main__':
    main()
