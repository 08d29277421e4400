import math

import numpy as np
import pytest
import torch

from torch_data.evaluation import (batch_iou_success, calculate_iou_match, detect_grasps,
                                   detection_errors, max_iou, peak_local_max,
                                   post_process_output, rectangle_iou)
from torch_data.targets import draw_targets, grasp_to_rectangle, rectangle_angle


def test_identical_rectangles_have_iou_one():
    rect = grasp_to_rectangle(40, 40, 0.4, 40, 20)
    assert rectangle_iou(rect, rect) == 1.0


def test_detection_errors_measure_against_the_nearest_ground_truth():
    truth = np.stack([grasp_to_rectangle(40, 40, math.radians(20), 30, 15),
                      grasp_to_rectangle(90, 90, math.radians(-60), 50, 25)])
    detected = grasp_to_rectangle(43, 44, math.radians(-75), 45, 22.5)   # near the first
    centre, angle, opening = detection_errors(detected, truth)
    assert centre == pytest.approx(5.0)
    assert angle == pytest.approx(85.0)              # 20 - (-75) = 95 degrees, mod 180
    assert opening == pytest.approx(1.5)


def test_angle_gate_rejects_31_degrees_and_keeps_29():
    a = grasp_to_rectangle(50, 50, 0.0, 40, 40)
    assert rectangle_iou(a, grasp_to_rectangle(50, 50, math.radians(31), 40, 40)) == 0.0
    assert rectangle_iou(a, grasp_to_rectangle(50, 50, math.radians(29), 40, 40)) > 0.5


def test_angle_difference_wraps_modulo_pi():
    a = grasp_to_rectangle(50, 50, math.radians(-85), 40, 10)
    b = grasp_to_rectangle(50, 50, math.radians(85), 40, 10)   # 10° apart across ±90°
    assert rectangle_iou(a, b) > 0.25


def test_shift_by_half_the_opening():
    # rows 10..30 x cols 10..50 (21 x 41 px) vs shifted 20 cols: 441 / (2*861 - 441)
    a = grasp_to_rectangle(20, 30, 0.0, 40, 20)
    b = grasp_to_rectangle(20, 50, 0.0, 40, 20)
    assert rectangle_iou(a, b) == pytest.approx(441 / 1281)
    # shifted 27 cols: 14*21 px overlap -> 294 / 1428 < 0.25
    c = grasp_to_rectangle(20, 57, 0.0, 40, 20)
    assert rectangle_iou(a, c) == pytest.approx(294 / 1428)
    assert max_iou(a, [c]) < 0.25 < max_iou(a, [c, b])


def test_thin_vertical_rectangles():
    # opening along rows (rows 30..70), jaw 2 px (cols 49..51): 123 px each
    a = grasp_to_rectangle(50, 50, math.pi / 2, 40, 2)
    assert rectangle_iou(a, grasp_to_rectangle(50, 51, math.pi / 2, 40, 2)) == pytest.approx(0.5)
    assert rectangle_iou(a, grasp_to_rectangle(50, 52, math.pi / 2, 40, 2)) == pytest.approx(0.2)


def test_rotated_diamonds_counted_on_the_integer_grid():
    a = np.array([[0, 2], [2, 4], [4, 2], [2, 0]], dtype=float)
    b = a + [0, 2]
    assert rectangle_iou(a, a) == 1.0
    assert rectangle_iou(a, b) == pytest.approx(5 / 21)


def test_negative_pixels_are_dropped_from_iou():
    partly_outside = np.array([[-10, 0], [-10, 10], [10, 10], [10, 0]], dtype=float)
    inside = np.array([[0, 0], [0, 10], [10, 10], [10, 0]], dtype=float)
    assert rectangle_iou(partly_outside, inside) == 1.0


def test_post_process_smooths_quality_and_angle_by_2_px_and_width_by_1_px():
    # Constant maps stay constant: quality 0.5, angle atan2(sin, cos) / 2 = pi / 8 for
    # cos = sin, width 0.2 x 150 = 30 px.
    full = np.ones((1, 31, 31), dtype=np.float32)
    quality, angle, width_px = post_process_output(0.5 * full, full, full, 0.2 * full)
    np.testing.assert_allclose(quality, 0.5, rtol=1e-6)
    np.testing.assert_allclose(angle, np.pi / 8, rtol=1e-6)
    np.testing.assert_allclose(width_px, 30.0, rtol=1e-6)
    # A unit impulse in the middle becomes a normalised Gaussian: its peak is
    # 1 / (2 pi sigma^2), sigma 2 px for the quality (0.0398) and 1 px for the width
    # (150 / (2 pi) = 23.9 px for a width of 1).
    impulse = np.zeros((1, 31, 31), dtype=np.float32)
    impulse[0, 15, 15] = 1.0
    quality, _, width_px = post_process_output(impulse, full, 0 * full, impulse)
    assert quality[15, 15] == pytest.approx(1 / (2 * np.pi * 4), rel=1e-3)
    assert quality.sum() == pytest.approx(1.0, rel=1e-4)
    assert width_px[15, 15] == pytest.approx(150 / (2 * np.pi), rel=2e-2)
    # mode='nearest': an edge impulse keeps more than its mass inside the image
    edge = np.zeros((1, 9), dtype=np.float32)
    edge[0, 0] = 1.0
    assert post_process_output(edge, edge, edge, edge)[0].sum() > 1.0


def bump(shape, row, col, height, sigma=4.0):
    r, c = np.mgrid[:shape[0], :shape[1]]
    return height * np.exp(-((r - row) ** 2 + (c - col) ** 2) / (2 * sigma ** 2))


def test_peak_local_max_picks_highest_excludes_border_and_threshold():
    image = bump((100, 100), 30, 60, 0.8) + bump((100, 100), 70, 40, 0.9) \
        + bump((100, 100), 5, 5, 1.0)   # highest, but within 20 px of the border
    assert peak_local_max(image).tolist() == [[70, 40]]
    assert peak_local_max(image, num_peaks=2).tolist() == [[70, 40], [30, 60]]
    assert peak_local_max(image * 0.2).shape == (0, 2)       # nothing strictly above 0.2
    assert peak_local_max(np.full((60, 60), 0.5)).shape == (0, 2)


def test_detect_grasps_uses_peak_angle_and_half_width_jaw():
    quality = bump((100, 100), 50, 40, 1.0)
    angle = np.full((100, 100), 0.3)
    width = np.full((100, 100), 30.0)
    (rect,) = detect_grasps(quality, angle, width)
    np.testing.assert_allclose(rect, grasp_to_rectangle(50, 40, 0.3, 30, 15))


def test_calculate_iou_match_end_to_end_from_target_maps():
    gt = grasp_to_rectangle(48, 52, 0.5, 45, 22)
    pos, cos, sin, width = draw_targets([gt], (96, 96))
    quality, angle, width_px = post_process_output(pos, cos, sin, width)
    assert calculate_iou_match(quality, angle, [gt], grasp_width=width_px)
    wrong = grasp_to_rectangle(48, 52, 0.5 + math.radians(40), 45, 22)
    assert not calculate_iou_match(quality, angle, [wrong], grasp_width=width_px)


def test_batch_iou_success_with_padding():
    gt = grasp_to_rectangle(48, 52, -0.2, 40, 20)
    maps = [torch.from_numpy(m)[None, None] for m in draw_targets([gt], (96, 96))]
    empty = [torch.zeros(1, 1, 96, 96)] * 4
    predictions = [torch.cat([m, e]) for m, e in zip(maps, empty)]
    grasps = torch.zeros(2, 3, 4, 2)
    grasps[0, 0] = torch.from_numpy(gt)
    grasps[1, 0] = torch.from_numpy(gt)
    assert batch_iou_success(predictions, grasps, torch.tensor([1, 1])) == [True, False]
    assert batch_iou_success(predictions, grasps, torch.tensor([0, 1])) == [False, False]


def test_two_equal_peaks_exactly_min_distance_apart_are_both_kept():
    """GG-CNN (scikit-image 0.26) keeps peaks exactly min_distance = 20 px apart."""
    image = np.zeros((100, 100))
    image[50, 40] = image[50, 60] = 1.0
    assert peak_local_max(image, num_peaks=2).tolist() == [[50, 40], [50, 60]]
    assert len(detect_grasps(image, np.zeros_like(image), no_grasps=2)) == 2


def test_angle_gate_keeps_a_tie_at_exactly_30_degrees():
    """Corners whose opening edges are exactly 30 degrees apart (in GG-CNN's own np.arctan2
    arithmetic) pass the gate; the same pair rotated a hair further does not."""
    a = np.array([[0.0, 0.0], [0.0, 10.0], [5.0, 10.0], [5.0, 0.0]]) + 50
    edge = np.array([-np.sin(np.pi / 6), np.cos(np.pi / 6)]) * 10   # (row, col), 30 degrees up
    b = np.array([[0.0, 0.0], edge, edge + [5 * np.cos(np.pi / 6), 5 * np.sin(np.pi / 6)],
                  [5 * np.cos(np.pi / 6), 5 * np.sin(np.pi / 6)]]) + 50
    difference = (rectangle_angle(b) - rectangle_angle(a) + np.pi / 2) % np.pi - np.pi / 2
    assert abs(difference) <= np.pi / 6
    assert rectangle_iou(a, b) > 0
    assert rectangle_angle(a) == float((np.arctan2(-0.0, 10.0) + np.pi / 2) % np.pi - np.pi / 2)
    c = grasp_to_rectangle(52, 55, np.pi / 6 + 1e-9, 10, 5)
    assert rectangle_iou(a, c) == 0.0
