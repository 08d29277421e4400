import math

import numpy as np
import pytest

from torch_data.targets import (crop_window, draw_targets, grasp_to_rectangle, normalise_depth,
                                polygon, ranked_quality, rectangle_angle, rectangle_center,
                                rectangle_length, rectangle_width, resample_square)


def pixel_set(rr, cc):
    return set(zip(rr.tolist(), cc.tolist()))


def test_polygon_axis_aligned_square_includes_boundary():
    rr, cc = polygon([1, 1, 3, 3], [1, 3, 3, 1])
    assert pixel_set(rr, cc) == {(r, c) for r in range(1, 4) for c in range(1, 4)}


def test_polygon_is_row_major():
    rr, cc = polygon([1, 1, 3, 3], [1, 3, 3, 1])
    assert list(zip(rr, cc)) == sorted(zip(rr, cc))


def test_polygon_drops_negative_pixels_without_shape():
    rr, cc = polygon([-1, -1, 1, 1], [-1, 1, 1, -1])
    assert pixel_set(rr, cc) == {(0, 0), (0, 1), (1, 0), (1, 1)}


def test_polygon_shape_clamps_upper_bound():
    rr, cc = polygon([0, 0, 5, 5], [0, 5, 5, 0], shape=(2, 3))
    assert pixel_set(rr, cc) == {(r, c) for r in range(2) for c in range(3)}


def test_polygon_fractional_corners_sample_integer_grid():
    rr, cc = polygon([0.5, 0.5, 2.5, 2.5], [0.5, 2.5, 2.5, 0.5])
    assert pixel_set(rr, cc) == {(1, 1), (1, 2), (2, 1), (2, 2)}


def test_polygon_diamond_is_l1_ball():
    rr, cc = polygon([0, 2, 4, 2], [2, 4, 2, 0])
    expected = {(r, c) for r in range(5) for c in range(5) if abs(r - 2) + abs(c - 2) <= 2}
    assert len(expected) == 13
    assert pixel_set(rr, cc) == expected


def test_polygon_triangle_includes_hypotenuse():
    rr, cc = polygon([0, 0, 4], [0, 4, 0])
    assert pixel_set(rr, cc) == {(r, c) for r in range(5) for c in range(5) if r + c <= 4}


def test_polygon_thinner_than_a_pixel_between_rows_is_empty():
    rr, cc = polygon([0.2, 0.2, 0.8, 0.8], [0, 5, 5, 0])
    assert rr.size == 0 and cc.size == 0


def test_polygon_rejects_bad_input():
    with pytest.raises(ValueError, match="vertices"):
        polygon([0, 1], [0, 1])
    with pytest.raises(ValueError, match="finite"):
        polygon([0, 1, np.nan], [0, 1, 2])


def test_grasp_rectangle_corners_and_properties():
    rect = grasp_to_rectangle(20, 30, 0.0, 40, 20)
    np.testing.assert_allclose(rect, [[10, 10], [10, 50], [30, 50], [30, 10]])
    assert rectangle_length(rect) == pytest.approx(40)
    assert rectangle_width(rect) == pytest.approx(20)
    assert rectangle_angle(rect) == pytest.approx(0.0)
    assert rectangle_center(rect).tolist() == [20, 30]


@pytest.mark.parametrize("angle", [-1.5, -0.7, 0.0, 0.3, 1.2])
def test_rectangle_angle_round_trips(angle):
    rect = grasp_to_rectangle(50, 50, angle, 30, 10)
    assert rectangle_angle(rect) == pytest.approx(angle)


def test_rectangle_center_truncates_like_ggcnn():
    rect = np.array([[0, 0], [0, 3], [3, 3], [3, 0]], dtype=float)  # mean 1.5 -> 1
    assert rectangle_center(rect).tolist() == [1, 1]


def test_draw_targets_centre_third_at_full_jaw_width():
    rect = grasp_to_rectangle(20, 30, 0.0, 30, 10)   # opening along columns
    pos, cos, sin, width = draw_targets([rect], (40, 60))
    # centre third: 10 px along the opening (cols 25..35), full 10 px jaw (rows 15..25)
    expected = np.zeros((40, 60), dtype=bool)
    expected[15:26, 25:36] = True
    np.testing.assert_array_equal(pos == 1, expected)
    np.testing.assert_allclose(width[expected], 30 / 150)
    assert np.all(width[~expected] == 0)
    assert np.all(cos == 1) and np.all(sin == 0)   # angle 0 inside, background cos=1/sin=0
    assert all(m.dtype == np.float32 for m in (pos, cos, sin, width))


def test_draw_targets_later_rectangle_overwrites_and_width_clips():
    first = grasp_to_rectangle(20, 20, 0.0, 30, 10)
    second = grasp_to_rectangle(20, 20, math.pi / 4, 300, 6)   # 300 px opening clips to 150
    pos, cos, sin, width = draw_targets([first, second], (40, 40))
    assert pos[20, 20] == 1
    assert cos[20, 20] == pytest.approx(0.0, abs=1e-6)     # cos(2*45°)
    assert sin[20, 20] == pytest.approx(1.0)
    assert width[20, 20] == pytest.approx(1.0)
    # a pixel of the first rectangle outside the thin second one keeps the first's values
    assert pos[25, 25] == 1 and cos[25, 25] == 1 and width[25, 25] == pytest.approx(0.2)


def test_draw_targets_paints_each_rectangles_quality_and_keeps_the_geometry():
    first = grasp_to_rectangle(20, 20, 0.0, 30, 10)
    second = grasp_to_rectangle(20, 26, math.pi / 2, 24, 6)
    binary = draw_targets([first, second], (40, 40))
    graded = draw_targets([first, second], (40, 40), quality=[0.5, 0.75])
    np.testing.assert_array_equal(graded[0] > 0, binary[0] > 0)
    for graded_map, binary_map in zip(graded[1:], binary[1:]):
        np.testing.assert_array_equal(graded_map, binary_map)
    assert graded[0][20, 26] == 0.75            # the later rectangle overwrites
    assert graded[0][20, 18] == 0.5             # the first one's pixels off the second
    assert set(np.unique(graded[0])) == {0.0, 0.5, 0.75}
    np.testing.assert_array_equal(draw_targets([first], (40, 40), quality=[1.0])[0],
                                  draw_targets([first], (40, 40))[0])
    with pytest.raises(ValueError, match="2 rectangles"):
        draw_targets([first, second], (40, 40), quality=[1.0])
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        draw_targets([first], (40, 40), quality=[0.0])
    with pytest.raises(ValueError, match=r"\(0, 1\]"):
        draw_targets([first], (40, 40), quality=[1.5])


def test_ranked_quality_is_linear_from_one_to_the_floor():
    np.testing.assert_allclose(ranked_quality(5, 0.5), [1.0, 0.875, 0.75, 0.625, 0.5])
    np.testing.assert_array_equal(ranked_quality(1, 0.5), [1.0])
    assert ranked_quality(0, 0.5).shape == (0,)
    np.testing.assert_array_equal(ranked_quality(4, 1.0), np.ones(4))
    for floor in (0.0, -0.1, 1.01):
        with pytest.raises(ValueError, match="quality floor"):
            ranked_quality(3, floor)


def test_draw_targets_vertical_opening():
    rect = grasp_to_rectangle(30, 30, math.pi / 2, 30, 4)
    pos, cos, sin, width = draw_targets([rect], (60, 60))
    rows, cols = np.nonzero(pos)
    assert (rows.min(), rows.max(), cols.min(), cols.max()) == (25, 35, 28, 32)
    assert cos[30, 30] == pytest.approx(-1.0)


def test_draw_targets_clips_to_map():
    rect = grasp_to_rectangle(0, 0, 0.0, 60, 20)
    pos, *_ = draw_targets([rect], (20, 20))
    rows, cols = np.nonzero(pos)
    assert rows.min() == 0 and cols.min() == 0 and rows.max() == 10 and cols.max() == 10


def test_normalise_depth_ignores_zeros():
    depth = np.array([[0.0, 1.0], [2.0, 3.0]], dtype=np.float32)
    out = normalise_depth(depth)
    np.testing.assert_allclose(out, [[0.0, -1.0], [0.0, 1.0]])
    assert normalise_depth(np.zeros((3, 3))).sum() == 0


def test_normalise_depth_clips_to_unit_range():
    out = normalise_depth(np.array([0.5, 0.5, 0.5, 5.0], dtype=np.float32))  # mean 1.625
    np.testing.assert_allclose(out, [-1.0, -1.0, -1.0, 1.0])


def test_crop_window_is_clamped_like_ggcnn():
    assert crop_window(240, 320, (480, 640), 300) == (90, 170)
    assert crop_window(10, 10, (480, 640), 300) == (0, 0)
    assert crop_window(479, 639, (480, 640), 300) == (180, 340)
    with pytest.raises(ValueError, match="crop"):
        crop_window(0, 0, (100, 100), 300)


def test_resample_square_maps_pixel_centres_by_nearest_neighbour():
    image = np.arange(16, dtype=np.float32).reshape(4, 4)
    np.testing.assert_array_equal(resample_square(image, 2), image[np.ix_([1, 3], [1, 3])])
    np.testing.assert_array_equal(resample_square(image, 8), image.repeat(2, 0).repeat(2, 1))
    assert resample_square(image, 4) is image
    with pytest.raises(ValueError, match="square"):
        resample_square(image[:3], 2)

