"""Write generated samples as Cornell- or Jacquard-layout folders, so upstream GG-CNN/GR-ConvNet
loaders (and ``torch_data.folders``) read them unchanged::

    python -m torch_data.export --out DIR --count N --seed S --format cornell|jacquard \\
        [--depth sgm|gt] [--objects MIN MAX] [--bin] [--split train|test] [--side PX] [--colour]

Sample ``i`` is item ``i`` of ``RcStreamDataset(S, split=..., objects=..., bin=...)`` (same
seeds, same retry of scenes without grasps), so an export is reproducible from its command line;
``DIR/export.json`` records the options and every sample's native seed. Files go into
sub-folders of 100 samples (``DIR/01``, ``DIR/02``, ...) because both loaders glob one level down.
``--depth`` picks the depth the loaders read: ``sgm`` (default; the stereo sensor's depth, 0
where unmatched) or ``gt`` (rendered ground truth).

Cornell (ggcnn.md 1.2): ``DIR/NN/pcdIIIIcpos.txt`` holds 4 lines "x y" (column row) per
rectangle, p0->p1 along the jaw opening as GG-CNN's ``Grasp.as_gr`` writes it, corners as exact
floats (17 significant digits) which the loaders round to integers; ``pcdIIIId.tiff`` is float32
depth in metres at full resolution; ``pcdIIIIr.png`` the left image as RGB (with ``--colour``, the
colour camera's image, every other file then in its frame too: see below). Unlike Cornell's
inpainted depth, SGM depth keeps its holes (0): upstream GG-CNN subtracts the plain mean, so its
inputs differ from ours there. Upstream crops hard-code 640x480: use the rc_visard65 preset
(the default) for files meant for them.

Jacquard (ggcnn.md 1.3): ``DIR/NN/IIII_<seed hex>_grasps.txt`` holds one grasp per line,
``x;y;theta;opening;jaws`` in image pixels (x = column, y = row, downwards), theta in degrees as
Jacquard defines it, i.e. horizontally mirrored: ``theta = -angle`` for our (GG-CNN) angle, which
GG-CNN's ``load_from_jacquard_file`` turns back with ``-theta/180*pi``. Jacquard repeats a grasp
with several jaw sizes; we write each annotated grasp once, with its own jaw size. Jacquard images
are square and 1024 px wide, and GG-CNN's loader assumes it: it scales every corner by
``output_size / 1024.0`` whatever the image size. So the exporter cuts the centred square of the
sample (side = the smaller image side), drops the grasps whose centre lies outside it, and
resamples it to ``--side`` pixels (default 1024; 0 keeps the square's own side, which
``torch_data.folders.JacquardDataset`` reads, since it scales by the real side, but upstream
does not). Resampling maps pixel centres (``x' = (x + 0.5) * k - 0.5``, lengths times ``k``);
depth and mask are resampled nearest-neighbour (no depth is blended across an edge or into a
hole), the image bilinearly. Files per sample: ``_perfect_depth.tiff`` (float32 metres; the file
GG-CNN and GR-ConvNet read, so it holds the ``--depth`` choice), ``_stereo_depth.tiff`` (always
the SGM depth, as Jacquard's simulated stereo depth), ``_RGB.png`` and ``_mask.png`` (255 on the
objects, 0 on support and bin).

``--colour`` turns the sensor's colour camera on and writes every file in its frame, as RGB-D
loaders expect one camera for all: the RGB files are its image, the depth files the depth
registered to it (``--depth gt``: its ground truth), the mask the left mask as it sees it, the
grasps moved into it (``items.ColourFrame``). For an rc_visard, whose colour camera is its left
camera, only the RGB files change.
"""

import argparse
import json
import math
import os

import numpy as np
from PIL import Image
from tqdm import tqdm

from .dataset import DEFAULT_SENSOR, RcStreamDataset
from .items import ColourFrame
from .targets import grasp_to_rectangle

IMAGES_PER_FOLDER = 100
FORMATS = ('cornell', 'jacquard')
DEPTHS = ('sgm', 'gt')
# Side of Jacquard's images, which GG-CNN's Jacquard loader hard-codes (corners * out/1024).
JACQUARD_SIDE = 1024


def cornell_lines(grasps):
    """Lines of a cpos.txt file for binding grasps: 4 corners "x y" (col row) per grasp."""
    lines = []
    for g in grasps:
        rect = grasp_to_rectangle(float(g['center_y']), float(g['center_x']), float(g['angle']),
                                  float(g['opening']), float(g['jaw']))
        # 17 significant digits round-trip exactly, so readers round exactly as we do
        lines += [f"{col:.17g} {row:.17g}" for row, col in rect]
    return lines


def jacquard_lines(grasps, top=0.0, left=0.0, scale=1.0):
    """Lines "x;y;theta;opening;jaws" of a Jacquard grasps file for binding grasps, in the frame
    of a square cut at (top, left) and resampled by ``scale`` (pixel centres mapped, see the
    module docstring). theta = -angle in degrees (Jacquard's mirrored convention)."""
    lines = []
    for g in grasps:
        x = (float(g['center_x']) - left + 0.5) * scale - 0.5
        y = (float(g['center_y']) - top + 0.5) * scale - 0.5
        theta = -math.degrees(float(g['angle']))
        lines.append(f"{x:.17g};{y:.17g};{theta:.17g};{float(g['opening']) * scale:.17g};"
                     f"{float(g['jaw']) * scale:.17g}")
    return lines


def centred_square(shape):
    """(top, left, side) of the largest centred square inside an image of ``shape``."""
    height, width = shape
    side = min(height, width)
    return (height - side) // 2, (width - side) // 2, side


def resample_nearest(image, side):
    """Square ``image`` resampled to side x side by nearest pixel centre (no new values)."""
    source = np.minimum(((np.arange(side) + 0.5) * image.shape[0] / side).astype(np.int64),
                        image.shape[0] - 1)
    return image[np.ix_(source, source)]


def _save_depth(path, depth):
    Image.fromarray(np.ascontiguousarray(depth, dtype=np.float32), mode='F').save(path)


def _folder(out_dir, index):
    folder = os.path.join(out_dir, f"{index // IMAGES_PER_FOLDER + 1:02d}")
    os.makedirs(folder, exist_ok=True)
    return folder


class ExportFrame:
    """The images and grasps of one sample in the camera an export is written in: the left
    camera's (its image grey as RGB), or with ``colour`` the colour camera's (the colour image,
    the depth registered to it, the mask and the grasps moved into it, ``items.ColourFrame``;
    the binding raises where the sample was generated without it)."""

    def __init__(self, sample, depth='sgm', colour=False):
        if depth not in DEPTHS:
            raise ValueError(f"depth must be one of {DEPTHS}, got {depth!r}")
        if not colour:
            self.rgb = np.stack([np.asarray(sample.left)] * 3, axis=-1)
            self.stereo_depth = np.array(sample.depth, dtype=np.float32)
            self.gt_depth = np.array(sample.depth_gt, dtype=np.float32)
            self.mask = np.array(sample.mask)
            self.grasps = sample.grasps
        else:
            frame = ColourFrame(sample)
            self.rgb = np.array(sample.colour)
            self.stereo_depth = np.array(sample.depth_registered, dtype=np.float32)
            self.gt_depth = np.array(sample.colour_depth_gt, dtype=np.float32)
            self.mask = frame.from_left(sample.mask, self.gt_depth)
            self.grasps = frame.grasps(sample.grasps)
        self.depth = self.stereo_depth if depth == 'sgm' else self.gt_depth


def write_cornell_sample(sample, out_dir, index, depth='sgm', colour=False):
    """Write one sample as ``pcdIIII{cpos.txt,d.tiff,r.png}``; returns the cpos.txt path."""
    frame = ExportFrame(sample, depth, colour)
    stem = os.path.join(_folder(out_dir, index), f"pcd{index:04d}")
    _save_depth(stem + 'd.tiff', frame.depth)
    Image.fromarray(frame.rgb).save(stem + 'r.png')
    with open(stem + 'cpos.txt', 'w') as handle:
        handle.writelines(line + '\n' for line in cornell_lines(frame.grasps))
    return stem + 'cpos.txt'


def write_jacquard_sample(sample, out_dir, index, depth='sgm', side=JACQUARD_SIDE, colour=False):
    """Write one sample as ``IIII_<seed>_{grasps.txt,perfect_depth.tiff,stereo_depth.tiff,
    RGB.png,mask.png}`` (centred square, resampled to ``side``, 0 = keep); returns the
    grasps.txt path."""
    if int(side) < 0:
        raise ValueError(f"side must be >= 0 (0 = the square's own side), got {side}")
    frame = ExportFrame(sample, depth, colour)
    top, left, square = centred_square(frame.depth.shape)
    side = int(side) or square
    scale = side / square
    window = (slice(top, top + square), slice(left, left + square))

    def fit(image):
        cut = image[window]
        return np.ascontiguousarray(cut if side == square else resample_nearest(cut, side))

    grasps = frame.grasps
    inside = ((grasps['center_x'] >= left) & (grasps['center_x'] < left + square) &
              (grasps['center_y'] >= top) & (grasps['center_y'] < top + square))
    stem = os.path.join(_folder(out_dir, index), f"{index:04d}_{sample.seed:016x}_")
    _save_depth(stem + 'perfect_depth.tiff', fit(frame.depth))
    _save_depth(stem + 'stereo_depth.tiff', fit(frame.stereo_depth))
    objects = np.where((frame.mask > 0) & (frame.mask < 255), 255, 0).astype(np.uint8)
    Image.fromarray(fit(objects)).save(stem + 'mask.png')
    rgb = Image.fromarray(np.ascontiguousarray(frame.rgb[window]))
    if side != square:
        rgb = rgb.resize((side, side), Image.BILINEAR)
    rgb.save(stem + 'RGB.png')
    with open(stem + 'grasps.txt', 'w') as handle:
        handle.writelines(line + '\n'
                          for line in jacquard_lines(grasps[inside], top, left, scale))
    return stem + 'grasps.txt'


def export(dataset, out_dir, count, fmt='cornell', depth='sgm', side=JACQUARD_SIDE,
           progress=False, colour=False):
    """Write samples 0..count-1 of ``dataset`` (an RcStreamDataset) below ``out_dir`` in layout
    ``fmt``, in the colour camera's frame with ``colour`` (its colour camera on); returns
    (grasp-file paths, native seeds)."""
    if int(count) < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {FORMATS}, got {fmt!r}")
    if depth not in DEPTHS:
        raise ValueError(f"depth must be one of {DEPTHS}, got {depth!r}")
    written, seeds = [], []
    for index in tqdm(range(int(count)), desc=f"export {fmt}", unit='sample',
                      disable=not progress):
        sample, seed = dataset.native_sample(index)
        if fmt == 'cornell':
            written.append(write_cornell_sample(sample, out_dir, index, depth, colour))
        else:
            written.append(write_jacquard_sample(sample, out_dir, index, depth, side, colour))
        seeds.append(seed)
    return written, seeds


def export_cornell(dataset, out_dir, count, depth='sgm'):
    """Cornell export of samples 0..count-1; returns the list of written cpos.txt paths."""
    return export(dataset, out_dir, count, 'cornell', depth)[0]


def main(argv=None):
    import sgmgrasp
    parser = argparse.ArgumentParser(prog='python -m torch_data.export', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--out', required=True, help='output folder (created if missing)')
    parser.add_argument('--count', type=int, default=100, help='number of samples')
    parser.add_argument('--seed', type=int, default=0, help='base seed of the sample stream')
    parser.add_argument('--format', choices=FORMATS, default='cornell', help='folder layout')
    parser.add_argument('--depth', choices=DEPTHS, default='sgm',
                        help='depth the loaders read: SGM stereo depth or rendered ground truth')
    parser.add_argument('--objects', type=int, nargs=2, default=(1, 1), metavar=('MIN', 'MAX'),
                        help='objects per scene')
    parser.add_argument('--bin', action='store_true', help='drop the objects into a bin')
    parser.add_argument('--split', choices=('train', 'test'), default='train',
                        help='training or held-out object families (and seeds)')
    parser.add_argument('--side', type=int, default=JACQUARD_SIDE,
                        help='jacquard only: side of the square images (1024 = Jacquard, which '
                             'GG-CNN assumes; 0 = the centred square unresampled)')
    parser.add_argument('--sensor', default=DEFAULT_SENSOR, choices=sgmgrasp.SENSORS)
    parser.add_argument('--config', type=json.loads, default=None,
                        help='extra native config keys as JSON, e.g. \'{"width": 320}\'')
    parser.add_argument('--colour', action='store_true',
                        help="the colour camera on, and every file in its frame: its RGB image, "
                             "the depth registered to it, the mask and grasps moved into it")
    parser.add_argument('--no-progress', action='store_true', help='hide the progress bar')
    args = parser.parse_args(argv)
    if args.count < 1:
        parser.error(f"--count must be >= 1, got {args.count}")
    if args.side < 0:
        parser.error(f"--side must be >= 0, got {args.side}")
    config = dict(args.config or {})
    if args.colour:
        config['colour'] = {**config.get('colour', {}), 'enabled': 1}
    try:
        dataset = RcStreamDataset(args.seed, split=args.split, objects=tuple(args.objects),
                                  bin=args.bin, sensor=args.sensor, length=args.count,
                                  config=config)
    except ValueError as error:
        parser.error(str(error))
    files, seeds = export(dataset, args.out, args.count, args.format, args.depth, args.side,
                          progress=not args.no_progress, colour=args.colour)
    options = {key: value for key, value in vars(args).items() if key not in ('out', 'no_progress')}
    options['objects'] = list(args.objects)
    with open(os.path.join(args.out, 'export.json'), 'w') as handle:
        json.dump({**options, 'sample_seeds': seeds}, handle, indent=1)
    print(f"wrote {len(files)} {args.format}-format samples ({args.depth} depth) to {args.out}")
    return files


if __name__ == '__main__':
    main()
