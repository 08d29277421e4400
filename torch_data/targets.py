"""GG-CNN grasp rectangles, training target maps and depth normalisation.

Everything here reproduces dougsm/ggcnn (``utils/dataset_processing/grasp.py`` and
``grasp_data.py``) in numpy and scikit-image, so that maps drawn here are the maps GG-CNN would draw:

* A rectangle is a 4x2 float array of corners in **(row, col)** order. The edge p0->p1 is the
  gripper-opening axis (its length is GG-CNN's ``GraspRectangle.length``, the width target),
  p1->p2 is the jaw size (``GraspRectangle.width``).
* Angles follow ``GraspRectangle.angle``: ``wrap(atan2(-drow, dcol))`` into [-pi/2, pi/2),
  positive = anticlockwise as seen in the image (rows point down).
* Polygons are rasterised by ``skimage.draw.polygon``, as GG-CNN rasterises them.
* Sines, cosines and arc tangents are the C library's (``math``), one rectangle at a time, where
  GG-CNN calls numpy's: the same IEEE operations on the same values, and numpy's own vector
  versions of these functions give other last bits on CPUs with AVX-512 (numpy#23523), which
  moved rectangle corners across pixel centres and made the generated data depend on the CPU.
  The C library's agree with numpy's wherever numpy uses no vector math of its own.
"""

import math

import numpy as np
import skimage.draw

# GG-CNN normalises the width target by a fixed 150 px (grasp_data.py), whatever the crop size.
WIDTH_SCALE = 150.0

# GG-CNN's four target maps, in the order of its network's heads and its loss terms, and the
# value each holds off the labelled pixels.
TARGET_MAPS = ('pos', 'cos', 'sin', 'width')
TARGET_BACKGROUND = {'pos': 0.0, 'cos': 1.0, 'sin': 0.0, 'width': 0.0}


def polygon(rows, cols, shape=None):
    """Pixels of a polygon: ``skimage.draw.polygon(rows, cols, shape)``, the rasteriser GG-CNN
    uses for its target maps and its IoU.

    Every integer grid point in ``[int(max(0, min)), ceil(max)]`` of each axis is tested and
    points on the boundary count (so negative pixels are dropped even without ``shape``); with
    ``shape`` the upper bounds are clamped to ``shape - 1``. Returns ``(rr, cc)`` in row-major
    order. Unlike skimage, fewer than 3 vertices or a non-finite one raise ``ValueError``.
    """
    rows = np.asarray(rows, dtype=np.float64).ravel()
    cols = np.asarray(cols, dtype=np.float64).ravel()
    if rows.shape != cols.shape or rows.size < 3:
        raise ValueError(f"polygon needs >= 3 vertices with matching rows/cols, got "
                         f"{rows.size} rows and {cols.size} cols")
    if not (np.all(np.isfinite(rows)) and np.all(np.isfinite(cols))):
        raise ValueError("polygon vertices must be finite")
    return skimage.draw.polygon(rows, cols, shape)


def grasp_to_rectangle(center_row, center_col, angle, length, width):
    """Corners of GG-CNN's ``Grasp(center, angle, length, width).as_gr`` (4x2, row/col, float64).

    ``length`` is the extent along the opening axis, ``width`` the jaw size.
    """
    xo = math.cos(angle)
    yo = math.sin(angle)
    y1 = center_row + length / 2 * yo
    x1 = center_col - length / 2 * xo
    y2 = center_row - length / 2 * yo
    x2 = center_col + length / 2 * xo
    return np.array([
        [y1 - width / 2 * xo, x1 - width / 2 * yo],
        [y2 - width / 2 * xo, x2 - width / 2 * yo],
        [y2 + width / 2 * xo, x2 + width / 2 * yo],
        [y1 + width / 2 * xo, x1 + width / 2 * yo],
    ], dtype=np.float64)


def rectangle_angle(points):
    """GG-CNN ``GraspRectangle.angle`` of the opening edge p0->p1, in [-pi/2, pi/2)."""
    d_col = float(points[1, 1] - points[0, 1])
    d_row = float(points[1, 0] - points[0, 0])
    return (math.atan2(-d_row, d_col) + math.pi / 2) % math.pi - math.pi / 2


def rectangle_length(points):
    """|p1 - p0|: extent along the opening axis (GG-CNN ``GraspRectangle.length``)."""
    return float(np.sqrt((points[1, 1] - points[0, 1]) ** 2 + (points[1, 0] - points[0, 0]) ** 2))


def rectangle_width(points):
    """|p2 - p1|: jaw size (GG-CNN ``GraspRectangle.width``)."""
    return float(np.sqrt((points[2, 1] - points[1, 1]) ** 2 + (points[2, 0] - points[1, 0]) ** 2))


def rectangle_center(points):
    """GG-CNN ``GraspRectangle.center``: corner mean truncated towards zero to integers."""
    return points.mean(axis=0).astype(np.int64)


def compact_polygon_coords(points, shape):
    """Pixels of the centre third (along the opening axis) at full jaw width, clipped to shape."""
    center = rectangle_center(points)
    compact = grasp_to_rectangle(center[0], center[1], rectangle_angle(points),
                                 rectangle_length(points) / 3, rectangle_width(points))
    return polygon(compact[:, 0], compact[:, 1], shape)


def check_quality_floor(floor, option='quality floor'):
    """``floor`` as a float in (0, 1], the quality target of the worst-ranked rectangle, else a
    ValueError naming ``option`` (the dataset's keyword or a command line's flag)."""
    if not 0.0 < float(floor) <= 1.0:
        raise ValueError(f"{option} must lie in (0, 1], got {floor}")
    return float(floor)


def ranked_quality(count, floor):
    """Quality targets for ``count`` rectangles listed best first: 1 for the best, ``floor`` for
    the worst, linear in the rank between (all 1 for a single rectangle)."""
    check_quality_floor(floor)
    if count <= 1:
        return np.ones(count)
    return 1.0 - (1.0 - floor) * np.arange(count) / (count - 1)


def draw_targets(rectangles, shape, quality=None):
    """GG-CNN training maps ``(pos, cos2θ, sin2θ, width/150)`` as float32 (H, W) arrays.

    As ``GraspRectangles.draw`` + ``GraspDatasetBase.__getitem__``: each rectangle paints its
    compact region (centre third, full jaw width) in order, later ones overwriting earlier ones;
    cos/sin are taken over the whole angle map, so background reads cos=1, sin=0; width is
    clipped to [0, 150] px and divided by 150. ``quality`` (one value in (0, 1] per rectangle)
    replaces GG-CNN's pos value 1.
    """
    if quality is None:
        quality = np.ones(len(rectangles))
    if len(quality) != len(rectangles):
        raise ValueError(f"{len(quality)} quality values for {len(rectangles)} rectangles")
    if not all(0.0 < value <= 1.0 for value in quality):
        raise ValueError("quality values must lie in (0, 1]")
    pos = np.zeros(shape, dtype=np.float64)
    # GG-CNN paints the angle and takes cos(2a), sin(2a) of the whole map (background a = 0:
    # cos 1, sin 0); painting each rectangle's cos(2a) and sin(2a) gives the same values.
    cos_map = np.ones(shape, dtype=np.float64)
    sin_map = np.zeros(shape, dtype=np.float64)
    width = np.zeros(shape, dtype=np.float64)
    for points, value in zip(rectangles, quality):
        points = np.asarray(points, dtype=np.float64)
        rr, cc = compact_polygon_coords(points, shape)
        angle = rectangle_angle(points)
        pos[rr, cc] = value
        cos_map[rr, cc] = math.cos(2 * angle)
        sin_map[rr, cc] = math.sin(2 * angle)
        width[rr, cc] = rectangle_length(points)
    width = np.clip(width, 0.0, WIDTH_SCALE) / WIDTH_SCALE
    return (pos.astype(np.float32), cos_map.astype(np.float32), sin_map.astype(np.float32),
            width.astype(np.float32))


def normalise_depth(depth):
    """Depth in metres -> network input, as the paper: subtract the mean of valid pixels only.

    Zero (unmatched) pixels are excluded from the mean and stay 0; the result is clipped to
    [-1, 1] like GG-CNN's ``DepthImage.normalise``. For inpainted data without zeros (Cornell,
    Jacquard) this is exactly GG-CNN's normalisation. An all-zero image stays all zero.
    """
    depth = np.asarray(depth, dtype=np.float32)
    valid = depth > 0
    out = np.zeros_like(depth)
    if valid.any():
        mean = depth[valid].mean(dtype=np.float64)
        out[valid] = np.clip(depth[valid] - mean, -1.0, 1.0)
    return out


def resample_square(image, side):
    """A square ``image`` resampled to ``side`` x ``side`` by nearest neighbour (pixel centres
    mapped onto pixel centres); the image itself when it already has that size."""
    source = image.shape[0]
    if image.shape[1] != source:
        raise ValueError(f"resample_square needs a square image, got {image.shape}")
    if source == side:
        return image
    index = np.minimum(((np.arange(side) + 0.5) * (source / side)).astype(np.int64), source - 1)
    return image[np.ix_(index, index)]


def crop_window(center_row, center_col, image_shape, crop):
    """GG-CNN's Cornell crop: ``(top, left)`` of a crop x crop window centred on a point, shifted
    to lie inside the image (``max(0, min(c - crop//2, size - crop))``)."""
    height, width = int(image_shape[0]), int(image_shape[1])
    if crop > height or crop > width:
        raise ValueError(f"crop={crop} must be <= image size {height}x{width}")
    top = max(0, min(int(center_row) - crop // 2, height - crop))
    left = max(0, min(int(center_col) - crop // 2, width - crop))
    return top, left
