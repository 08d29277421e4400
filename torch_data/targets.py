"""GG-CNN grasp rectangles, training target maps and depth normalisation.

Everything here reproduces dougsm/ggcnn (``utils/dataset_processing/grasp.py`` and
``grasp_data.py``) in plain numpy, so that maps drawn here are the maps GG-CNN would draw:

* A rectangle is a 4x2 float array of corners in **(row, col)** order. The edge p0->p1 is the
  gripper-opening axis (its length is GG-CNN's ``GraspRectangle.length``, the width target),
  p1->p2 is the jaw size (``GraspRectangle.width``).
* Angles follow ``GraspRectangle.angle``: ``wrap(atan2(-drow, dcol))`` into [-pi/2, pi/2),
  positive = anticlockwise as seen in the image (rows point down).
* Polygons are rasterised with the exact semantics of ``skimage.draw.polygon`` (see
  :func:`polygon`) so that we do not depend on scikit-image.
"""

import math

import numpy as np

# GG-CNN normalises the width target by a fixed 150 px (grasp_data.py), whatever the crop size.
WIDTH_SCALE = 150.0

# skimage/_shared/geometry.pyx labels a grid point within this distance of a vertex as VERTEX.
_VERTEX_TOLERANCE = 1e-12


def _grid_points_in_polygon(poly_x, poly_y, x, y):
    """Vectorised ``skimage._shared.geometry.point_in_polygon`` (O'Rourke's crossing test).

    Returns True where the point is INSIDE, on an EDGE or on a VERTEX; skimage counts all three
    as members of the polygon, so pixel centres on the boundary are included.
    """
    right_crossings = np.zeros(x.shape, dtype=np.int64)
    left_crossings = np.zeros(x.shape, dtype=np.int64)
    on_vertex = np.zeros(x.shape, dtype=bool)
    x1 = poly_x[-1] - x
    y1 = poly_y[-1] - y
    for vx, vy in zip(poly_x, poly_y):
        x0 = vx - x
        y0 = vy - y
        on_vertex |= (-_VERTEX_TOLERANCE < x0) & (x0 < _VERTEX_TOLERANCE) & \
                     (-_VERTEX_TOLERANCE < y0) & (y0 < _VERTEX_TOLERANCE)
        # The division is only used where the edge straddles the ray, i.e. y1 != y0.
        with np.errstate(divide='ignore', invalid='ignore'):
            crossing_x = (x0 * y1 - x1 * y0) / (y1 - y0)
        right_crossings += ((y0 > 0) != (y1 > 0)) & (crossing_x > 0)
        left_crossings += ((y0 < 0) != (y1 < 0)) & (crossing_x < 0)
        x1, y1 = x0, y0
    on_edge = (right_crossings & 1) != (left_crossings & 1)
    inside = (right_crossings & 1) == 1
    return on_vertex | on_edge | inside


def polygon(rows, cols, shape=None):
    """Pixels of a polygon, exactly as ``skimage.draw.polygon(rows, cols, shape)``.

    Every integer grid point in ``[int(max(0, min)), ceil(max)]`` of each axis is tested (so
    negative pixels are dropped even without ``shape``); with ``shape`` the upper bounds are
    clamped to ``shape - 1``. Returns ``(rr, cc)`` intp arrays in row-major order.
    """
    rows = np.asarray(rows, dtype=np.float64).ravel()
    cols = np.asarray(cols, dtype=np.float64).ravel()
    if rows.shape != cols.shape or rows.size < 3:
        raise ValueError(f"polygon needs >= 3 vertices with matching rows/cols, got "
                         f"{rows.size} rows and {cols.size} cols")
    if not (np.all(np.isfinite(rows)) and np.all(np.isfinite(cols))):
        raise ValueError("polygon vertices must be finite")
    min_row = int(max(0.0, rows.min()))
    max_row = int(math.ceil(rows.max()))
    min_col = int(max(0.0, cols.min()))
    max_col = int(math.ceil(cols.max()))
    if shape is not None:
        max_row = min(int(shape[0]) - 1, max_row)
        max_col = min(int(shape[1]) - 1, max_col)
    if max_row < min_row or max_col < min_col:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty.copy()
    grid_r, grid_c = np.meshgrid(np.arange(min_row, max_row + 1, dtype=np.float64),
                                 np.arange(min_col, max_col + 1, dtype=np.float64),
                                 indexing='ij')
    member = _grid_points_in_polygon(cols, rows, grid_c, grid_r)
    return grid_r[member].astype(np.intp), grid_c[member].astype(np.intp)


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
    d_col = points[1, 1] - points[0, 1]
    d_row = points[1, 0] - points[0, 0]
    return (math.atan2(-d_row, d_col) + math.pi / 2) % math.pi - math.pi / 2


def rectangle_length(points):
    """|p1 - p0|: extent along the opening axis (GG-CNN ``GraspRectangle.length``)."""
    return float(math.hypot(points[1, 1] - points[0, 1], points[1, 0] - points[0, 0]))


def rectangle_width(points):
    """|p2 - p1|: jaw size (GG-CNN ``GraspRectangle.width``)."""
    return float(math.hypot(points[2, 1] - points[1, 1], points[2, 0] - points[1, 0]))


def rectangle_center(points):
    """GG-CNN ``GraspRectangle.center``: corner mean truncated towards zero to integers."""
    return points.mean(axis=0).astype(np.int64)


def compact_polygon_coords(points, shape):
    """Pixels of the centre third (along the opening axis) at full jaw width, clipped to shape."""
    center = rectangle_center(points)
    compact = grasp_to_rectangle(center[0], center[1], rectangle_angle(points),
                                 rectangle_length(points) / 3, rectangle_width(points))
    return polygon(compact[:, 0], compact[:, 1], shape)


def draw_targets(rectangles, shape):
    """GG-CNN training maps ``(pos, cos2θ, sin2θ, width/150)`` as float32 (H, W) arrays.

    As ``GraspRectangles.draw`` + ``GraspDatasetBase.__getitem__``: each rectangle paints its
    compact region (centre third, full jaw width) in order, later ones overwriting earlier ones;
    cos/sin are taken over the whole angle map, so background reads cos=1, sin=0; width is
    clipped to [0, 150] px and divided by 150.
    """
    pos = np.zeros(shape, dtype=np.float64)
    angle = np.zeros(shape, dtype=np.float64)
    width = np.zeros(shape, dtype=np.float64)
    for points in rectangles:
        points = np.asarray(points, dtype=np.float64)
        rr, cc = compact_polygon_coords(points, shape)
        pos[rr, cc] = 1.0
        angle[rr, cc] = rectangle_angle(points)
        width[rr, cc] = rectangle_length(points)
    width = np.clip(width, 0.0, WIDTH_SCALE) / WIDTH_SCALE
    return (pos.astype(np.float32), np.cos(2 * angle).astype(np.float32),
            np.sin(2 * angle).astype(np.float32), width.astype(np.float32))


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


def crop_window(center_row, center_col, image_shape, crop):
    """GG-CNN's Cornell crop: ``(top, left)`` of a crop x crop window centred on a point, shifted
    to lie inside the image (``max(0, min(c - crop//2, size - crop))``)."""
    height, width = int(image_shape[0]), int(image_shape[1])
    if crop > height or crop > width:
        raise ValueError(f"crop={crop} must be <= image size {height}x{width}")
    top = max(0, min(int(center_row) - crop // 2, height - crop))
    left = max(0, min(int(center_col) - crop // 2, width - crop))
    return top, left
