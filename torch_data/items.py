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
# What the network sees: the depth (GG-CNN), the colour image, or both (GG-CNN's RGB-D input:
# depth first, then red, green, blue), and how many channels each gives.
INPUTS = ('depth', 'rgb', 'rgbd')
INPUT_CHANNELS = {'depth': 1, 'rgb': 3, 'rgbd': 4}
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


def normalise_rgb(rgb):
    """An (H, W, 3) uint8 colour image -> (3, H, W) network input, as GG-CNN's ``Image.normalise``:
    scaled to [0, 1], the mean of all its values subtracted."""
    image = np.asarray(rgb, dtype=np.float32) / 255.0
    image -= image.mean(dtype=np.float64)
    return np.ascontiguousarray(image.transpose(2, 0, 1))


class ColourFrame:
    """Where the left camera's pixels land in the colour camera's image, for labels and crop
    centres: a point at depth z of left pixel (row, col), seen by the colour camera (its axes
    the left camera's, its centre at ``position``). The identity where the colour camera is the
    left camera itself (an rc_visard's), so those items keep the left camera's labels exactly."""

    def __init__(self, sample):
        self.left, self.colour = sample.intrinsics, sample.colour_camera
        c, k = self.colour, self.left
        self.identity = (not c['position'].any() and (c['width'], c['height']) == (k['width'], k['height'])
                         and (c['fx'], c['fy'], c['cx'], c['cy']) == (k['fx'], k['fy'], k['cx'], k['cy']))

    def point(self, row, col, z):
        """(row, col, scale) in the colour image of a left pixel seen at depth z; ``scale`` is
        how much larger a small length there looks in the colour image."""
        if self.identity:
            return row, col, 1.0
        k, c = self.left, self.colour
        x, y, zc = (np.array([(col - k['cx']) * z / k['fx'], (row - k['cy']) * z / k['fy'], z])
                    - c['position'])
        return c['fy'] * y / zc + c['cy'], c['fx'] * x / zc + c['cx'], c['fx'] / k['fx'] * z / zc

    def from_left(self, image, colour_depth):
        """``image`` of the left camera (e.g. the mask) as the colour camera sees it: each colour
        pixel seen at ``colour_depth`` (its z, 0 = nothing) takes the value of the left pixel
        nearest to where that point lies in the left image, 0 where it lies outside it or
        nothing is seen."""
        image = np.asarray(image)
        if self.identity:
            return image.copy()
        k, c = self.left, self.colour
        z = np.asarray(colour_depth, dtype=np.float64)
        rows, cols = np.indices(z.shape, dtype=np.float64)
        x = (cols - c['cx']) * z / c['fx'] + c['position'][0]
        y = (rows - c['cy']) * z / c['fy'] + c['position'][1]
        zl = z + c['position'][2]
        seen = (z > 0) & (zl > 0)
        with np.errstate(divide='ignore', invalid='ignore'):
            left_col = np.round(np.where(seen, k['fx'] * x / zl + k['cx'], -1)).astype(np.int64)
            left_row = np.round(np.where(seen, k['fy'] * y / zl + k['cy'], -1)).astype(np.int64)
        inside = seen & (left_col >= 0) & (left_col < image.shape[1]) & (left_row >= 0) & \
            (left_row < image.shape[0])
        out = np.zeros(z.shape + image.shape[2:], dtype=image.dtype)
        out[inside] = image[left_row[inside], left_col[inside]]
        return out

    def grasps(self, grasps):
        """The binding grasps as the colour camera sees them: a copy with each centre moved as a
        point at the mean depth of its contacts (the jaws close in a plane about parallel to the
        image) and its opening and jaw scaled there; the angle is kept (the axes are shared)."""
        moved = np.array(grasps, copy=True)
        if self.identity:
            return moved
        for g in moved:
            z = 0.5 * (float(g['contact_a'][2]) + float(g['contact_b'][2]))
            g['center_y'], g['center_x'], scale = self.point(float(g['center_y']), float(g['center_x']), z)
            g['opening'] *= scale
            g['jaw'] *= scale
        return moved

    def rectangles(self, grasps):
        """The grasps' rectangles (N, 4, 2) in the colour image, rounded as
        ``rectangles_from_grasps``."""
        return rectangles_from_grasps(self.grasps(grasps))


def window_side(settings, seed, shape):
    """Side of the square image window item ``seed`` is cropped from (``crop`` unzoomed)."""
    zoom_min, zoom_max = settings.zoom
    unit = hash64(b'sgmgrasp.zoom', seed) / 2.0 ** 64
    zoom = zoom_min * (zoom_max / zoom_min) ** unit
    return max(1, min(int(round(settings.crop / zoom)), min(shape)))


def crop_center(settings, sample, rects, seed, shape, window, frame=None):
    """(row, col) the window is centred on, by ``settings.crop_mode``; ``frame``: the
    ColourFrame the image is in, None for the left camera's."""
    height, width = shape
    if settings.crop_mode == 'random':
        # Uniform over the positions of the (zoomed) window inside the image.
        return (window // 2 + hash64(b'sgmgrasp.crop', seed, 0) % (height - window + 1),
                window // 2 + hash64(b'sgmgrasp.crop', seed, 1) % (width - window + 1))
    if settings.crop_mode == 'center' and len(rects):
        center = rects.reshape(-1, 2).mean(axis=0).astype(np.int64)
        return int(center[0]), int(center[1])
    if settings.crop_mode == 'objects':
        objects = sample.object_pixels()
        rows, cols = np.nonzero(objects)
        if rows.size:
            if frame is None:
                return int(rows.mean()), int(cols.mean())
            row, col, _ = frame.point(rows.mean(), cols.mean(), float(sample.depth_gt[objects].mean()))
            return int(row), int(col)
    return height // 2, width // 2


def convert(settings, sample, index, seed):
    """Item ``index`` (generated from ``seed``) of ``sample``. ``settings`` holds the dataset's
    crop, crop_mode, zoom, quality_floor, best_last, max_grasps, output and objects."""
    crop = settings.crop
    # With the colour image the item is the colour camera's: the depth registered to it, the
    # labels moved into it.
    frame = ColourFrame(sample) if settings.inputs != 'depth' else None
    depth = np.array(sample.depth if frame is None else sample.depth_registered, dtype=np.float32)
    if crop > min(depth.shape):
        raise ValueError(f"crop={crop} must be <= image size {depth.shape[0]}x{depth.shape[1]}")
    rects = rectangles_from_grasps(sample.grasps) if frame is None else frame.rectangles(sample.grasps)
    window = window_side(settings, seed, depth.shape)
    top, left = crop_window(*crop_center(settings, sample, rects, seed, depth.shape, window, frame),
                            depth.shape, window)
    inputs = []
    if settings.inputs in ('depth', 'rgbd'):
        inputs.append(normalise_depth(resample_square(depth[top:top + window, left:left + window], crop))[None])
    if settings.inputs in ('rgb', 'rgbd'):
        rgb = np.asarray(sample.colour)[top:top + window, left:left + window]
        inputs.append(normalise_rgb(resample_square(rgb, crop)))
    x = np.concatenate(inputs) if len(inputs) > 1 else inputs[0]
    rects = (rects - np.array([top, left], dtype=np.float64)) * (crop / window)
    quality = ranked_quality(len(rects), settings.quality_floor)
    order = slice(None, None, -1) if settings.best_last else slice(None)
    maps = draw_targets(rects[order], (crop, crop), quality[order])
    kept = min(len(rects), settings.max_grasps)
    grasps = np.zeros((settings.max_grasps, 4, 2), dtype=np.float32)
    grasps[:kept] = rects[:kept]
    item = {'x': torch.from_numpy(x)}
    for name, values in zip(TARGET_MAPS, maps):
        item[name] = torch.from_numpy(values[None])
    item.update(grasps=torch.from_numpy(grasps), num_grasps=torch.tensor(kept),
                index=torch.tensor(index), crop_offset=torch.tensor([top, left]))
    if settings.output == 'full':
        item.update(full_extras(sample, np.array(sample.depth, dtype=np.float32), settings.objects[1]))
        if frame is not None:
            item.update(colour=torch.from_numpy(np.array(sample.colour)), depth_registered=torch.from_numpy(depth))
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
