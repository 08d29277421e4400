"""Readers for Cornell- and Jacquard-layout folders, with GG-CNN's semantics (dougsm/ggcnn
``utils/data/{cornell,jacquard}_data.py`` and ``grasp.py``), yielding the same item dicts as
``RcStreamDataset`` (without augmentation: rotation 0, zoom 1, as the paper's protocol).

* Cornell: ``root/<sub>/pcdXXXXcpos.txt`` (4 lines "x y" per rectangle, corners rounded to
  integer (row, col); a rectangle with an unparsable/NaN line is skipped) and the depth
  ``pcdXXXXd.tiff`` (float32 metres). The crop is GG-CNN's: centred on the mean ground-truth
  corner and shifted inside the image.
* Jacquard: ``root/<sub>/*_grasps.txt`` (lines "x;y;theta;opening;jaws") and
  ``*_perfect_depth.tiff``. Each line becomes ``Grasp((y, x), -theta deg, opening, jaws)``;
  the whole image is normalised and resized to ``output_size`` and the corners scaled by
  ``output_size / image side`` (1024 for real Jacquard, GG-CNN's constant) then truncated to
  integers as GG-CNN's rotate(0) does. The resize is bilinear with antialiasing (torch), which
  approximates skimage.transform.resize.

Depth is normalised by ``normalise_depth`` (mean of non-zero pixels, clip to [-1, 1]); for these
inpainted/perfect depth images, which have no zeros, that is GG-CNN's normalisation.

``inputs`` ('depth', 'rgb' or 'rgbd', as ``RcStreamDataset``'s) adds the RGB image
(``pcdXXXXr.png``, ``*_RGB.png``) as GG-CNN's ``include_rgb`` does: cut and resized as the depth,
then scaled to [0, 1] minus its mean, behind the depth channel.
"""

import glob
import math
import os

import numpy as np
import torch
from PIL import Image
from torch.utils.data import Dataset, default_collate

from .items import INPUTS, normalise_rgb
from .targets import TARGET_MAPS, crop_window, draw_targets, grasp_to_rectangle, normalise_depth


def read_depth_tiff(path):
    """A single-channel float TIFF as float32 (H, W)."""
    with Image.open(path) as image:
        depth = np.array(image, dtype=np.float32)
    if depth.ndim != 2:
        raise ValueError(f"{path}: expected a single-channel depth image, got shape "
                         f"{depth.shape}")
    return depth


def load_cornell_rectangles(path):
    """(N, 4, 2) float64 integer-valued (row, col) corners of a Cornell ``cpos.txt`` file."""
    with open(path) as handle:
        lines = [line for line in handle.read().splitlines() if line.strip()]
    rects = []
    for start in range(0, len(lines) - 3, 4):
        try:
            corners = []
            for line in lines[start:start + 4]:
                x, y = line.split()[:2]
                corners.append([int(round(float(y))), int(round(float(x)))])
        except ValueError:          # GG-CNN: "Some files contain weird values" (NaN)
            continue
        rects.append(corners)
    return np.array(rects, dtype=np.float64).reshape(-1, 4, 2)


def load_jacquard_rectangles(path, scale):
    """(N, 4, 2) corners of a Jacquard ``_grasps.txt`` file, scaled then truncated to ints."""
    rects = []
    with open(path) as handle:
        for line in handle:
            if not line.strip():
                continue
            x, y, theta, opening, jaws = (float(v) for v in line.strip().split(';'))
            rects.append(grasp_to_rectangle(y, x, -theta / 180.0 * math.pi, opening, jaws))
    rects = np.array(rects, dtype=np.float64).reshape(-1, 4, 2) * scale
    return np.trunc(rects)


def read_rgb(path):
    """An image file as uint8 (H, W, 3)."""
    with Image.open(path) as image:
        return np.array(image.convert('RGB'))


def _item(channels, rects, index, offset):
    """The item of input ``channels`` (C, H, W) and corners ``rects`` in its pixels."""
    maps = draw_targets(rects, channels.shape[1:])
    item = {'x': torch.from_numpy(np.ascontiguousarray(channels, dtype=np.float32))}
    for name, values in zip(TARGET_MAPS, maps):
        item[name] = torch.from_numpy(values[None])
    item.update(grasps=torch.from_numpy(rects.astype(np.float32)),
                num_grasps=torch.tensor(len(rects)), index=torch.tensor(index),
                crop_offset=torch.tensor(offset))
    return item


class _FolderDataset(Dataset):
    pattern = None

    def __init__(self, root, output_size=300, limit=None, inputs='depth'):
        if inputs not in INPUTS:
            raise ValueError(f"inputs must be one of {INPUTS}, got {inputs!r}")
        self.root = root
        self.output_size = int(output_size)
        self.inputs = inputs
        files = sorted(glob.glob(os.path.join(root, '*', self.pattern)))
        if not files:
            raise FileNotFoundError(f"no '*/{self.pattern}' files under {root!r} (the layout "
                                    f"needs one level of sub-folders)")
        if limit is not None:
            files = files[:int(limit)]
        self.grasp_files = np.array(files)

    def __len__(self):
        return len(self.grasp_files)

    def __repr__(self):
        inputs = f", inputs={self.inputs!r}" if self.inputs != 'depth' else ''
        return (f"{type(self).__name__}(root={self.root!r}, output_size={self.output_size}, "
                f"samples={len(self)}{inputs})")

    def _channels(self, depth_input, rgb_image):
        """The item's input, depth first: ``depth_input()`` the network's depth square and
        ``rgb_image()`` the RGB file's, each cut as GG-CNN's loader cuts it (called only where
        ``inputs`` takes it)."""
        channels = []
        if self.inputs in ('depth', 'rgbd'):
            channels.append(depth_input()[None])
        if self.inputs in ('rgb', 'rgbd'):
            channels.append(normalise_rgb(rgb_image()))
        return np.concatenate(channels)


class CornellDataset(_FolderDataset):
    """Cornell-layout folder as GG-CNN reads it (see the module docstring)."""
    pattern = 'pcd*cpos.txt'

    def __getitem__(self, index):
        grasp_file = str(self.grasp_files[index])
        depth = read_depth_tiff(grasp_file.replace('cpos.txt', 'd.tiff'))
        rects = load_cornell_rectangles(grasp_file)
        if len(rects):
            center = rects.reshape(-1, 2).mean(axis=0).astype(np.int64)
        else:
            center = np.array(depth.shape) // 2
        top, left = crop_window(center[0], center[1], depth.shape, self.output_size)
        window = (slice(top, top + self.output_size), slice(left, left + self.output_size))
        channels = self._channels(lambda: normalise_depth(depth[window]),
                                  lambda: read_rgb(grasp_file.replace('cpos.txt', 'r.png'))[window])
        return _item(channels, rects - [top, left], index, [top, left])


class JacquardDataset(_FolderDataset):
    """Jacquard-layout folder as GG-CNN reads it (see the module docstring)."""
    pattern = '*_grasps.txt'

    def __getitem__(self, index):
        grasp_file = str(self.grasp_files[index])
        depth = read_depth_tiff(grasp_file.replace('grasps.txt', 'perfect_depth.tiff'))
        if depth.shape[0] != depth.shape[1]:
            raise ValueError(f"{grasp_file}: Jacquard depth must be square, got {depth.shape}")
        rects = load_jacquard_rectangles(grasp_file, self.output_size / depth.shape[0])
        side = self.output_size

        def resize(image):
            planes = torch.from_numpy(np.asarray(image, dtype=np.float32).reshape(
                image.shape[:2] + (-1,))).permute(2, 0, 1)[None]
            resized = torch.nn.functional.interpolate(planes, size=(side, side), mode='bilinear',
                                                      align_corners=False, antialias=True)
            return resized[0].permute(1, 2, 0).reshape((side, side) + image.shape[2:]).numpy()

        # GG-CNN normalises Jacquard's depth before resizing it, its RGB image after
        channels = self._channels(lambda: resize(normalise_depth(depth)),
                                  lambda: resize(read_rgb(grasp_file.replace('grasps.txt', 'RGB.png'))))
        return _item(channels, rects, index, [0, 0])


def collate_grasps(items):
    """default_collate, but ``grasps`` are zero-padded to the batch's largest count (folder
    datasets carry every rectangle of a file; ``num_grasps`` says how many are valid)."""
    most = max(int(item['grasps'].shape[0]) for item in items)
    padded = []
    for item in items:
        grasps = torch.zeros((most, 4, 2), dtype=torch.float32)
        grasps[:item['grasps'].shape[0]] = item['grasps']
        padded.append({**item, 'grasps': grasps})
    return default_collate(padded)


def open_folder(root, fmt, output_size=300, limit=None, inputs='depth'):
    """CornellDataset or JacquardDataset by name ('cornell' | 'jacquard')."""
    readers = {'cornell': CornellDataset, 'jacquard': JacquardDataset}
    if fmt not in readers:
        raise ValueError(f"format must be one of {sorted(readers)}, got {fmt!r}")
    return readers[fmt](root, output_size=output_size, limit=limit, inputs=inputs)
