"""The paper's scene experiments on the stream: a load carrier (section IV-E) and clutter
(Fig. 10), each a same-run comparison of two GG-CNNs on the same held-out scenes.

* ``carrier``: model A trains on plain scenes, model B on bin scenes with the paper's camera
  tilt limit (15 degrees, ``camera_tilt_max_bin_deg``). Both are scored on held-out bin
  scenes of one object, split by the object's distance to the nearest inner wall (its closest
  visible point, from the ground-truth depth and mask): "near" within half the gripper's
  opening (5 cm: a fully open gripper centred on the object then reaches past the wall), else
  "centre". Per group: GG-CNN's IoU success, how often the predicted rectangle is centred on
  a wall (the mask under its centre), and how often its fingers meet a wall, from the scene
  geometry (``Sample.finger_test``, the annotator's own finger test; the fingers descend to the
  ground-truth depth at the rectangle's centre, so a rectangle across a wall's rim, fingers
  beside the wall, does not count as meeting it).
* ``clutter``: model C trains on single objects, model D on a 50/50 mix of single-object and
  2-3-object scenes. Both are scored on held-out 2-3-object scenes: IoU success, and the
  fraction of predicted grasps whose fingers meet another object than the one under the
  rectangle's centre, by the same finger test.

Everything else is the ``cpu`` recipe (sensor mode, crop, training options), held-out families
(``family_split(0)``), labels at the paper's density, GG-CNN's rule unchanged. Every % comes
with its count. The paper's figures are printed beside ours; where they disagree, the
difference is reported as measured.

    .venv/bin/python benchmarks/scene_experiments.py                  # both, about 30 min each on 2 cores
    .venv/bin/python benchmarks/scene_experiments.py --experiment carrier --steps 300 --train-samples 300
    .venv/bin/python benchmarks/scene_experiments.py --full           # the paper's sizes (a larger machine)
"""

import argparse
import json
import os
import time

import numpy as np
import torch

from torch_data.cache import CachedSamples, make_loader
from torch_data.dataset import RcStreamDataset
from torch_data.evaluation import detect_grasp_parameters, matches_ground_truth, post_process_output
from torch_data.recipes import RECIPES
from torch_data.targets import grasp_to_rectangle
from torch_data.train import train

import sgmgrasp

GRIPPER_OPENING_M = sgmgrasp.default_config()['annotation']['gripper_max_opening']
# The load carrier's inner size (the library's default bin, centred on the world origin).
BIN_INNER = (sgmgrasp.default_config()['bin_inner_x'], sgmgrasp.default_config()['bin_inner_y'])
NEAR_WALL_M = GRIPPER_OPENING_M / 2
PAPER = {  # section IV-E and Fig. 10
    'carrier': "paper: bin-trained 100 % centre / 90 % near walls; plane-trained 76 % / 0 % "
               "(good grasps found, real load carrier)",
    'clutter': "paper: training with up to 3 objects cut predicted grasps colliding with "
               "another object by about 30 %",
}


def datasets(recipe, seed, split, objects, bin_scenes, length):
    return RcStreamDataset(seed, split=split, objects=objects, bin=bin_scenes, crop=recipe.crop,
                           length=length, **(recipe.stream_options() if split == 'train' else {}),
                           config=recipe.native_config(training=split == 'train'))


def train_model(name, parts, recipe, steps, workers, seed):
    """A GG-CNN trained on the concatenation of ``parts`` (dataset, count) with the recipe."""
    started = time.perf_counter()
    cached = torch.utils.data.ConcatDataset(
        [CachedSamples(dataset, count, workers, f'{name}: training set') for dataset, count in parts])
    loader = make_loader(cached, recipe.batch_size, 0, shuffle=True, seed=seed)
    torch.manual_seed(seed)
    model = recipe.model()
    train(model, loader, [], epochs=1, batches_per_epoch=steps, steps=steps, eval_every=steps + 1,
          seed=seed, **recipe.training_options())
    model.eval()
    return model, time.perf_counter() - started


def predict(model, item):
    """GG-CNN's one detection on ``item``: (row, col, angle, length, jaw) in crop pixels, or None."""
    with torch.no_grad():
        maps = model(item['x'][None].to(memory_format=torch.channels_last))
    detections = detect_grasp_parameters(*post_process_output(*(m[0] for m in maps)))
    return detections[0] if detections else None


def wall_distance(sample, instance):
    """Distance (m) of object ``instance``'s closest visible point to the nearest inner wall."""
    info = sample.intrinsics
    rows, cols = np.nonzero(np.asarray(sample.mask) == instance)
    z = np.asarray(sample.depth_gt)[rows, cols].astype(np.float64)
    points = np.stack([(cols - info['cx']) * z / info['fx'], (rows - info['cy']) * z / info['fy'], z,
                       np.ones_like(z)])
    world = (np.asarray(sample.camera_pose) @ points)[:2]
    return float(np.min(np.minimum(BIN_INNER[0] / 2 - np.abs(world[0]), BIN_INNER[1] / 2 - np.abs(world[1]))))


def score(models, dataset, count, measure):
    """Per model: correct, total, and ``measure``'s counts, over ``count`` scenes of ``dataset``.

    ``measure(sample, detection_in_image, success)`` returns {key: 0/1} to add up; its 'group'
    entry, if any, names the group the scene counts in."""
    results = {name: {} for name in models}
    kept = []
    for index in range(count):
        item, sample = dataset.get_with_sample(index)
        top, left = (int(v) for v in item['crop_offset'])
        truth = item['grasps'][:int(item['num_grasps'])].numpy()
        entry = {'index': index, 'x': item['x'][0].numpy(), 'grasps': truth}
        for name, model in models.items():
            detection = predict(model, item)
            detected = [] if detection is None else [grasp_to_rectangle(*detection)]
            success = matches_ground_truth(detected, truth)
            image = None if detection is None else (detection[0] + top, detection[1] + left,
                                                    *detection[2:4])
            counts = measure(sample, image, success)
            group = counts.pop('group', 'all')
            bucket = results[name].setdefault(group, {'correct': 0, 'total': 0})
            bucket['correct'] += int(success)
            bucket['total'] += 1
            for key, value in counts.items():
                bucket[key] = bucket.get(key, 0) + int(value)
            entry[name] = detected[0] if detected else None
        if len(kept) < 8:
            kept.append(entry)
    return results, kept


def blocker_of(sample, image_detection):
    """What the predicted rectangle's fingers meet (mask value), None when clear, or 'none'
    when nothing was detected or the ground truth is empty under its centre."""
    if image_detection is None:
        return 'none'
    row, col, angle, length = image_detection
    if length <= 0 or np.asarray(sample.depth_gt)[row, col] <= 0:
        return 'none'
    clear, blocker = sample.finger_test(float(col), float(row), angle, length)
    return None if clear else blocker


def carrier(args, recipe):
    sizes = (10000, 10000, 1000) if args.full else (args.train_samples, args.train_samples, args.test_scenes)
    plain = datasets(recipe, args.seed, 'train', (1, 1), False, None)
    binned = datasets(recipe, args.seed, 'train', (1, 1), True, None)
    models, seconds = {}, {}
    for name, dataset, count in (('A (plain)', plain, sizes[0]), ('B (bin)', binned, sizes[1])):
        models[name], seconds[name] = train_model(name, [(dataset, count)], recipe, args.steps,
                                                  args.workers, args.seed)
        torch.save(models[name].state_dict(), os.path.join(args.out, f"carrier_{name[0]}.pt"))
    test = datasets(recipe, args.test_seed, 'test', (1, 1), True, sizes[2])

    def measure(sample, detection, success):
        group = 'near' if wall_distance(sample, 1) < NEAR_WALL_M else 'centre'
        blocker = blocker_of(sample, detection)
        on_wall = detection is not None and \
            int(np.asarray(sample.mask)[detection[0], detection[1]]) == sgmgrasp.MASK_BIN
        return {'group': group, 'wall_hits': blocker == sgmgrasp.MASK_BIN, 'on_wall': on_wall,
                'detected': blocker != 'none'}

    results, kept = score(models, test, sizes[2], measure)
    return {'results': results, 'train_seconds': seconds, 'sizes': sizes}, kept


def clutter(args, recipe):
    sizes = (15000, 7500, 1000) if args.full else (args.train_samples, args.train_samples // 2,
                                                   args.test_scenes)
    single = datasets(recipe, args.seed, 'train', (1, 1), False, None)
    several = datasets(recipe, args.seed + 1, 'train', (2, 3), False, None)
    models, seconds = {}, {}
    models['C (single)'], seconds['C (single)'] = train_model(
        'C (single)', [(single, sizes[0])], recipe, args.steps, args.workers, args.seed)
    models['D (mixed)'], seconds['D (mixed)'] = train_model(
        'D (mixed)', [(single, sizes[1]), (several, sizes[0] - sizes[1])], recipe, args.steps,
        args.workers, args.seed)
    for name, model in models.items():
        torch.save(model.state_dict(), os.path.join(args.out, f"clutter_{name[0]}.pt"))
    test = datasets(recipe, args.test_seed, 'test', (2, 3), False, sizes[2])

    def measure(sample, detection, success):
        blocker = blocker_of(sample, detection)
        under = 0 if detection is None else int(np.asarray(sample.mask)[detection[0], detection[1]])
        other = isinstance(blocker, int) and 0 < blocker < 255 and blocker != under
        return {'collisions': other, 'detected': blocker != 'none'}

    results, kept = score(models, test, sizes[2], measure)
    return {'results': results, 'train_seconds': seconds, 'sizes': sizes}, kept


def pct(part, whole):
    return f"{part}/{whole} = {100 * part / whole:.1f}%" if whole else f"{part}/0"


def report(name, outcome):
    lines = [f"== {name}: training sizes {outcome['sizes'][:-1]}, {outcome['sizes'][-1]} held-out scenes"]
    for model, groups in outcome['results'].items():
        for group, r in sorted(groups.items()):
            extra = ''.join(f", {label} {pct(r[key], r['total'])}"
                            for key, label in (('on_wall', 'centred on a wall'),
                                               ('wall_hits', 'fingers meet a wall'),
                                               ('collisions', 'fingers meet another object'))
                            if key in r)
            lines.append(f"{model:<12} {group:<7} IoU success {pct(r['correct'], r['total'])}{extra}")
    lines.append(PAPER[name])
    return lines


def save_picture(kept, path, title):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    models = [key for key in kept[0] if key not in ('index', 'x', 'grasps')]
    colours = ['tab:red', 'tab:blue']
    fig, axes = plt.subplots(1, len(kept), figsize=(3 * len(kept), 3.3))
    for ax, entry in zip(np.atleast_1d(axes), kept):
        ax.imshow(entry['x'], cmap='gray')
        for rect in entry['grasps'][:8]:
            ax.plot(*np.append(rect, rect[:1], axis=0)[:, ::-1].T, color='tab:green', lw=0.8)
        for model, colour in zip(models, colours):
            if entry[model] is not None:
                rect = entry[model]
                ax.plot(*np.append(rect, rect[:1], axis=0)[:, ::-1].T, color=colour, lw=1.6)
        ax.set_title(f"scene {entry['index']}", fontsize=8)
        ax.axis('off')
    fig.suptitle(f"{title}: green ground truth; " +
                 ", ".join(f"{c.split(':')[1]} {m}" for m, c in zip(models, colours)), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--experiment', choices=('carrier', 'clutter', 'both'), default='both')
    parser.add_argument('--steps', type=int, default=1500, help='training steps per model')
    parser.add_argument('--train-samples', type=int, default=1500, help='training images per model')
    parser.add_argument('--test-scenes', type=int, default=300)
    parser.add_argument('--full', action='store_true', help="the paper's sizes (10k bin scenes; "
                        "7.5k + 7.5k clutter scenes; 1000 held-out scenes)")
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--test-seed', type=int, default=11)
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--out', default='out/scene_experiments')
    args = parser.parse_args(argv)
    for name in ('steps', 'train_samples', 'test_scenes'):
        if getattr(args, name) < 2:
            raise SystemExit(f"--{name.replace('_', '-')} must be >= 2")
    os.makedirs(args.out, exist_ok=True)
    recipe = RECIPES['cpu']
    summary = {'recipe': recipe.name, 'args': vars(args)}
    for name, run in (('carrier', carrier), ('clutter', clutter)):
        if args.experiment not in (name, 'both'):
            continue
        started = time.perf_counter()
        outcome, kept = run(args, recipe)
        outcome['seconds'] = time.perf_counter() - started
        summary[name] = outcome
        print("\n".join(report(name, outcome)), flush=True)
        save_picture(kept[:6], os.path.join(args.out, f'{name}.png'),
                     'held-out bin scenes' if name == 'carrier' else 'held-out 2-3-object scenes')
    with open(os.path.join(args.out, 'scene_experiments.json'), 'w') as handle:
        json.dump(summary, handle, indent=2)
    print(f"wrote {args.out}/scene_experiments.json and the pictures")
    return summary


if __name__ == '__main__':
    main()
