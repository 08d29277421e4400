"""The items of ``RcStreamDataset``: a binding Sample cut into GG-CNN's input and targets.

The crop window (its side from the item's zoom, its position from the crop mode), the
normalised depth resampled to the crop, the target maps drawn from every ground-truth
rectangle, the padded ground truth and, for ``output='full'``, the scene's full-resolution
arrays. Every choice an item makes at random is drawn from its sample seed, so an item's bytes
depend only on the sample and the dataset's settings.
"""

import numpy as np
import torch

from .splits import hash64
from .targets import (TARGET_MAPS, crop_window, draw_targets, grasp_to_rectangle, normalise_depth,
                      ranked_quality, resample_square)

CROP_MODES = ('center', 'random', 'objects')
# The largest zoom factor an item may draw (a window of crop / 8 pixels, resampled to crop).
MAX_ZOOM = 8.0


def check_zoom(zoom, option='zoom'):
    """``zoom`` as a (min, max) pair of floats with 0 < min <= max <= MAX_ZOOM, else a
    ValueError naming ``option`` (the dataset's keyword or a command line's flag)."""
    try:
        zoom_min, zoom_max = (float(z) for z in zoom)
    except (TypeError, ValueError):
        raise ValueError(f"{option} must be (min, max), got {zoom!r}") from None
    if not 0.0 < zoom_min <= zoom_max <= MAX_ZOOM:
        raise ValueError(f"{option} must be (min, max) with 0 < min <= max <= {MAX_ZOOM:g}, "
                         f"got {zoom}")
    return zoom_min, zoom_max


def rectangles_from_grasps(grasps):
    """Binding grasps (structured array) -> (N, 4, 2) GG-CNN corners (row, col), float64,
    rounded to integers as GG-CNN's Cornell loader rounds the corners it reads from a file."""
    rects = [grasp_to_rectangle(float(g['center_y']), float(g['center_x']), float(g['angle']),
                                float(g['opening']), float(g['jaw'])) for g in grasps]
    if not rects:
        return np.zeros((0, 4, 2))
    return np.round(np.stack(rects))


def window_side(settings, seed, shape):
    """Side of the square image window item ``seed`` is cropped from (``crop`` unzoomed)."""
    zoom_min, zoom_max = settings.zoom
    unit = hash64(b'sgmgrasp.zoom', seed) / 2.0 ** 64
    zoom = zoom_min * (zoom_max / zoom_min) ** unit
    return max(1, min(int(round(settings.crop / zoom)), min(shape)))


def crop_center(settings, sample, rects, seed, shape, window):
    """(row, col) the window is centred on, by ``settings.crop_mode``."""
    height, width = shape
    if settings.crop_mode == 'random':
        # Uniform over the positions of the (zoomed) window inside the image.
        return (window // 2 + hash64(b'sgmgrasp.crop', seed, 0) % (height - window + 1),
                window // 2 + hash64(b'sgmgrasp.crop', seed, 1) % (width - window + 1))
    if settings.crop_mode == 'center' and len(rects):
        center = rects.reshape(-1, 2).mean(axis=0).astype(np.int64)
        return int(center[0]), int(center[1])
    if settings.crop_mode == 'objects':
        rows, cols = np.nonzero(sample.object_pixels())
        if rows.size:
            return int(rows.mean()), int(cols.mean())
    return height // 2, width // 2


def convert(settings, sample, index, seed):
    """Item ``index`` (generated from ``seed``) of ``sample``. ``settings`` holds the dataset's
    crop, crop_mode, zoom, quality_floor, best_last, max_grasps, output and objects."""
    crop = settings.crop
    depth = np.array(sample.depth, dtype=np.float32)
    if crop > min(depth.shape):
        raise ValueError(f"crop={crop} must be <= image size {depth.shape[0]}x{depth.shape[1]}")
    rects = rectangles_from_grasps(sample.grasps)
    window = window_side(settings, seed, depth.shape)
    top, left = crop_window(*crop_center(settings, sample, rects, seed, depth.shape, window),
                            depth.shape, window)
    x = normalise_depth(resample_square(depth[top:top + window, left:left + window], crop))
    rects = (rects - np.array([top, left], dtype=np.float64)) * (crop / window)
    quality = ranked_quality(len(rects), settings.quality_floor)
    order = slice(None, None, -1) if settings.best_last else slice(None)
    maps = draw_targets(rects[order], (crop, crop), quality[order])
    kept = min(len(rects), settings.max_grasps)
    grasps = np.zeros((settings.max_grasps, 4, 2), dtype=np.float32)
    grasps[:kept] = rects[:kept]
    item = {'x': torch.from_numpy(x[None])}
    for name, values in zip(TARGET_MAPS, maps):
        item[name] = torch.from_numpy(values[None])
    item.update(grasps=torch.from_numpy(grasps), num_grasps=torch.tensor(kept),
                index=torch.tensor(index), crop_offset=torch.tensor([top, left]))
    if settings.output == 'full':
        item.update(full_extras(sample, depth, settings.objects[1]))
    return item


def full_extras(sample, depth, max_objects):
    """The full-resolution arrays of ``output='full'``, the objects padded to ``max_objects``."""
    families = np.full(max_objects, -1, dtype=np.int64)
    is_mesh = np.zeros(max_objects, dtype=bool)
    poses = np.zeros((max_objects, 4, 4), dtype=np.float64)
    for k, obj in enumerate(sample.objects[:max_objects]):
        families[k] = obj['family_id']   # the mesh's index among mesh_dirs' files where is_mesh
        is_mesh[k] = obj['source'] == 'mesh_dir'
        poses[k] = obj['pose_camera']
    return {
        'left': torch.from_numpy(np.array(sample.left)),
        'right': torch.from_numpy(np.array(sample.right)),
        'depth': torch.from_numpy(depth),
        'depth_gt': torch.from_numpy(np.array(sample.depth_gt, dtype=np.float32)),
        'disparity': torch.from_numpy(np.array(sample.disparity, dtype=np.float32)),
        'mask': torch.from_numpy(np.array(sample.mask)),
        'intrinsics': {k: float(v) for k, v in sample.intrinsics.items()},
        'camera_pose': torch.from_numpy(np.array(sample.camera_pose, dtype=np.float64)),
        'object_family': torch.from_numpy(families),
        'object_is_mesh': torch.from_numpy(is_mesh),
        'object_pose_camera': torch.from_numpy(poses),
        'num_objects': torch.tensor(min(len(sample.objects), max_objects)),
    }
