"""A grid of labelled samples, to check by eye that the grasp rectangles sit across the objects.

Rows: 1 object and 3 objects, each on the plane and in a bin; columns: consecutive samples of
the same stream ``torch_data.export`` writes (``RcStreamDataset(seed)`` item i). Each cell is
the left image (or ``--background depth``: the SGM depth, holes black) with every annotated
rectangle drawn: opening edges (p0->p1, p2->p3, along which the gripper closes) in red, jaw
edges (p1->p2, p3->p0, where the fingers sit) in green.

    .venv/bin/python benchmarks/labelled_samples.py             # out/labelled_samples.png
    .venv/bin/python benchmarks/labelled_samples.py --columns 6 --background depth
"""

import argparse
import os
import time

import numpy as np

from torch_data.dataset import DEFAULT_SENSOR, RcStreamDataset
from torch_data.targets import grasp_to_rectangle

import sgmgrasp

ROWS = [((1, 1), False), ((3, 3), False), ((1, 1), True), ((3, 3), True)]


def draw_rectangles(ax, grasps):
    """Draw every grasp rectangle on ``ax`` (image coordinates: x = column, y = row)."""
    for g in grasps:
        rect = grasp_to_rectangle(float(g['center_y']), float(g['center_x']), float(g['angle']),
                                  float(g['opening']), float(g['jaw']))
        rows, cols = rect[:, 0], rect[:, 1]
        for start, colour, width in ((0, 'red', 0.9), (2, 'red', 0.9),
                                     (1, 'lime', 1.3), (3, 'lime', 1.3)):
            end = (start + 1) % 4
            ax.plot([cols[start], cols[end]], [rows[start], rows[end]], color=colour, lw=width)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--out', default='out/labelled_samples.png')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--columns', type=int, default=4, help='samples per row')
    parser.add_argument('--split', choices=('train', 'test'), default='train')
    parser.add_argument('--background', choices=('left', 'depth'), default='left')
    parser.add_argument('--sensor', default=DEFAULT_SENSOR, choices=sgmgrasp.SENSORS)
    args = parser.parse_args(argv)
    if args.columns < 1:
        parser.error(f"--columns must be >= 1, got {args.columns}")

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from tqdm import tqdm

    fig, axes = plt.subplots(len(ROWS), args.columns, squeeze=False,
                             figsize=(3.4 * args.columns, 2.8 * len(ROWS)))
    started = time.perf_counter()
    total_grasps = 0
    with tqdm(total=len(ROWS) * args.columns, desc='generating', unit='sample') as bar:
        for row, (objects, bin_) in enumerate(ROWS):
            dataset = RcStreamDataset(args.seed, split=args.split, objects=objects, bin=bin_,
                                      sensor=args.sensor, length=args.columns)
            for column in range(args.columns):
                sample, seed = dataset.native_sample(column)
                ax = axes[row][column]
                if args.background == 'left':
                    ax.imshow(sample.left, cmap='gray', vmin=0, vmax=255)
                else:
                    depth = np.array(sample.depth)
                    valid = depth[depth > 0]
                    low, high = np.percentile(valid, (1, 99)) if valid.size else (0, 1)
                    ax.imshow(np.ma.masked_where(depth <= 0, depth), cmap='viridis',
                              vmin=low, vmax=high)
                    ax.set_facecolor('black')
                draw_rectangles(ax, sample.grasps)
                total_grasps += len(sample.grasps)
                ax.set_xlim(-0.5, sample.left.shape[1] - 0.5)
                ax.set_ylim(sample.left.shape[0] - 0.5, -0.5)
                ax.set_xticks([])
                ax.set_yticks([])
                ax.set_title(f"#{column} seed {seed:016x}: {len(sample.grasps)} grasps",
                             fontsize=7)
                if column == 0:
                    ax.set_ylabel(f"{objects[0]} object{'s' if objects[0] > 1 else ''}, "
                                  f"{'bin' if bin_ else 'plane'}", fontsize=9)
                bar.update()
            dataset.close()
    elapsed = time.perf_counter() - started
    fig.suptitle("red: opening edges, green: jaw edges", fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    fig.savefig(args.out, dpi=110)
    count = len(ROWS) * args.columns
    print(f"{count} samples, {total_grasps} grasps, generated in {elapsed:.1f} s "
          f"({elapsed / count:.2f} s/sample, 1 thread)")
    print(f"wrote {args.out}")


if __name__ == '__main__':
    main()
