"""Write generated samples as a Cornell-layout folder, so upstream GG-CNN/GR-ConvNet loaders (and
``torch_data.folders.CornellDataset``) read them unchanged (``python -m torch_data.export``).

Layout (ggcnn.md section 5): ``OUT/01/pcdNNNNcpos.txt`` (4 lines "x y" per rectangle, p0->p1
along the jaw opening, corners as exact floats, which the loaders round), ``pcdNNNNd.tiff`` (float32
metres at full resolution) and ``pcdNNNNr.png`` (the left image as RGB). Unlike Cornell's own
depth, SGM depth keeps its holes (0 = unmatched): upstream GG-CNN subtracts the plain mean, so
its inputs will differ from ours there. Upstream crops hard-code 640x480; use the rc_visard65
preset (640x480) for files meant for them. File numbers are the sample indices.
"""

import argparse
import json
import os

import numpy as np
from PIL import Image

from .dataset import RcStreamDataset
from .targets import grasp_to_rectangle

IMAGES_PER_FOLDER = 100


def cornell_lines(grasps):
    """Lines of a cpos.txt file for binding grasps: 4 corners "x y" (col row) per grasp."""
    lines = []
    for g in grasps:
        rect = grasp_to_rectangle(float(g['center_y']), float(g['center_x']), float(g['angle']),
                                  float(g['opening']), float(g['jaw']))
        # 17 significant digits round-trip exactly, so readers round exactly as we do
        lines += [f"{col:.17g} {row:.17g}" for row, col in rect]
    return lines


def export_cornell(dataset, out_dir, count):
    """Write samples 0..count-1 of ``dataset`` (an RcStreamDataset) below ``out_dir``.

    Returns the list of written grasp-file paths."""
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    written = []
    for index in range(count):
        sample, _ = dataset.native_sample(index)
        folder = os.path.join(out_dir, f"{index // IMAGES_PER_FOLDER + 1:02d}")
        os.makedirs(folder, exist_ok=True)
        stem = os.path.join(folder, f"pcd{index:04d}")
        Image.fromarray(np.array(sample.depth, dtype=np.float32), mode='F').save(stem + 'd.tiff')
        Image.fromarray(np.array(sample.left)).convert('RGB').save(stem + 'r.png')
        with open(stem + 'cpos.txt', 'w') as handle:
            handle.writelines(line + '\n' for line in cornell_lines(sample.grasps))
        written.append(stem + 'cpos.txt')
    return written


def main(argv=None):
    parser = argparse.ArgumentParser(prog='python -m torch_data.export', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('out', help='output folder')
    parser.add_argument('--count', type=int, default=100)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--split', choices=('train', 'test'), default='train')
    parser.add_argument('--objects', type=int, nargs=2, default=(1, 1))
    parser.add_argument('--sensor', default='rc_visard65', choices=('rc_visard65', 'rc_visard160'))
    parser.add_argument('--config', type=json.loads, default=None)
    args = parser.parse_args(argv)
    dataset = RcStreamDataset(args.seed, split=args.split, objects=tuple(args.objects),
                              sensor=args.sensor, length=args.count, config=args.config)
    files = export_cornell(dataset, args.out, args.count)
    print(f"wrote {len(files)} Cornell-format samples to {args.out}")


if __name__ == '__main__':
    main()
