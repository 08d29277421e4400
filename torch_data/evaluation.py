"""GG-CNN post-processing, grasp detection and the IoU success rule.

Reproduces dougsm/ggcnn ``models/common.py: post_process_output``, ``grasp.py: detect_grasps``,
``GraspRectangle.iou`` and ``evaluation.py: calculate_iou_match`` with the library GG-CNN itself
calls, scikit-image:

* smoothing: ``skimage.filters.gaussian(·, sigma, preserve_range=True)`` (``mode='nearest'``,
  ``truncate=4``) with sigma 2 for quality and angle, 1 for width; the angle is
  ``torch.atan2(sin, cos) / 2`` on the network's float32 output, as GG-CNN computes it;
* peaks: ``skimage.feature.peak_local_max(q, min_distance=20, threshold_abs=0.2, num_peaks=n)``
  with its default ``exclude_border=True``; a predicted rectangle has
  ``length = width_map[peak]`` and jaw ``width = length / 2``;
* success: some predicted rectangle has, against some ground-truth rectangle, an angle difference
  (mod pi) of at most 30 degrees and IoU strictly greater than 0.25, both polygons rasterised by
  ``skimage.draw.polygon`` without a shape (lower clamp at 0, no upper clamp).
"""

import numpy as np
import scipy.ndimage
import skimage.feature
import skimage.filters
import torch

from .targets import (TARGET_MAPS, WIDTH_SCALE, grasp_to_rectangle, polygon, rectangle_angle,
                      rectangle_length)

Q_SIGMA = 2.0
ANGLE_SIGMA = 2.0
WIDTH_SIGMA = 1.0
PEAK_MIN_DISTANCE = 20
PEAK_THRESHOLD = 0.2
IOU_THRESHOLD = 0.25
ANGLE_THRESHOLD = np.pi / 6


def post_process_output(pos, cos, sin, width):
    """Network maps (H, W) -> smoothed (quality, angle in rad, width in px), float64 numpy."""
    pos, cos, sin, width = (torch.as_tensor(t).detach().cpu().float()
                            for t in (pos, cos, sin, width))
    quality = pos.numpy().squeeze()
    angle = (torch.atan2(sin, cos) / 2.0).numpy().squeeze()
    width = width.numpy().squeeze() * WIDTH_SCALE
    return (skimage.filters.gaussian(quality, Q_SIGMA, preserve_range=True),
            skimage.filters.gaussian(angle, ANGLE_SIGMA, preserve_range=True),
            skimage.filters.gaussian(width, WIDTH_SIGMA, preserve_range=True))


def peak_local_max(image, min_distance=PEAK_MIN_DISTANCE, threshold_abs=PEAK_THRESHOLD,
                   num_peaks=1):
    """GG-CNN's call of ``skimage.feature.peak_local_max``: (K, 2) row/col, best first."""
    image = np.asarray(image)
    if image.ndim != 2:
        raise ValueError(f"image must be 2-D, got shape {image.shape}")
    return skimage.feature.peak_local_max(image, min_distance=min_distance,
                                          threshold_abs=threshold_abs, num_peaks=num_peaks)


def detect_grasp_parameters(quality, angle, width=None, no_grasps=1):
    """The grasps of GG-CNN ``detect_grasps`` as (row, col, angle, length, jaw), best first."""
    grasps = []
    for row, col in peak_local_max(quality, num_peaks=no_grasps):
        if width is None:
            length, jaw = 60.0, 30.0          # GG-CNN's Grasp defaults
        else:
            length = float(width[row, col])
            jaw = length / 2
        grasps.append((int(row), int(col), float(angle[row, col]), length, jaw))
    return grasps


def detect_grasps(quality, angle, width=None, no_grasps=1):
    """GG-CNN ``detect_grasps``: a list of predicted rectangles (4x2 row/col float64)."""
    return [grasp_to_rectangle(*grasp) for grasp in detect_grasp_parameters(quality, angle, width, no_grasps)]


def rectangle_iou(rect, other, angle_threshold=ANGLE_THRESHOLD):
    """GG-CNN ``GraspRectangle.iou``: 0 if the angles differ by more than angle_threshold."""
    rect = np.asarray(rect, dtype=np.float64)
    other = np.asarray(other, dtype=np.float64)
    angle_difference = (rectangle_angle(rect) - rectangle_angle(other) + np.pi / 2) % np.pi \
        - np.pi / 2
    if abs(angle_difference) > angle_threshold:
        return 0.0
    rr1, cc1 = polygon(rect[:, 0], rect[:, 1])
    rr2, cc2 = polygon(other[:, 0], other[:, 1])
    if rr1.size == 0 or rr2.size == 0:
        return 0.0
    canvas = np.zeros((max(rr1.max(), rr2.max()) + 1, max(cc1.max(), cc2.max()) + 1),
                      dtype=np.int64)
    canvas[rr1, cc1] += 1
    canvas[rr2, cc2] += 1
    union = np.count_nonzero(canvas)
    if union == 0:
        return 0.0
    return np.count_nonzero(canvas == 2) / union


def max_iou(rect, ground_truth):
    """Best IoU of one rectangle against a sequence of ground-truth rectangles (0 if none)."""
    return max((rectangle_iou(rect, gt) for gt in ground_truth), default=0.0)


def matches_ground_truth(detected, ground_truth):
    """The success test of ``calculate_iou_match`` on rectangles already detected."""
    return any(max_iou(rect, ground_truth) > IOU_THRESHOLD for rect in detected)


def calculate_iou_match(quality, angle, ground_truth, no_grasps=1, grasp_width=None):
    """GG-CNN ``calculate_iou_match``: True if a detected grasp has IoU > 0.25 with some GT."""
    return matches_ground_truth(detect_grasps(quality, angle, grasp_width, no_grasps),
                                ground_truth)


def batch_iou_success(predictions, grasps, num_grasps, no_grasps=1):
    """Per-sample success for a batch: predictions = (pos, cos, sin, width), each (N, 1, H, W);
    grasps (N, M, 4, 2) padded ground truth with num_grasps (N,) valid entries."""
    pos, cos, sin, width = (t.detach().cpu() for t in predictions)
    grasps = torch.as_tensor(grasps).cpu().numpy()
    counts = torch.as_tensor(num_grasps).cpu().numpy()
    results = []
    for i in range(pos.shape[0]):
        quality, angle, width_px = post_process_output(pos[i], cos[i], sin[i], width[i])
        results.append(calculate_iou_match(quality, angle, grasps[i, :counts[i]], no_grasps,
                                           width_px))
    return results


def count_iou_successes(chunk):
    """Successes of ``batch_iou_success`` on a chunk ``(maps, grasps, num_grasps)`` of numpy
    arrays: a picklable unit of scoring for worker processes."""
    maps, grasps, num_grasps = chunk
    return int(sum(batch_iou_success([torch.from_numpy(m) for m in maps], torch.from_numpy(grasps),
                                     torch.from_numpy(num_grasps))))


def precision_autocast(device, precision):
    """torch.autocast to bfloat16 for ``precision='bf16'``, a no-op context for 'fp32'."""
    return torch.autocast(torch.device(device).type, torch.bfloat16,
                          enabled=precision == 'bf16')


@torch.no_grad()
def detection_errors(detected, ground_truth):
    """How one detected rectangle misses the ground truth nearest to its centre:
    (centre distance px, angle difference degrees in [0, 90], opening ratio detected / truth)."""
    centres = np.asarray(ground_truth, dtype=np.float64).mean(axis=1)
    distances = np.linalg.norm(centres - detected.mean(axis=0), axis=1)
    nearest = ground_truth[int(np.argmin(distances))]
    angle = (rectangle_angle(detected) - rectangle_angle(nearest) + np.pi / 2) % np.pi - np.pi / 2
    return (float(distances.min()), float(np.degrees(abs(angle))),
            rectangle_length(detected) / max(rectangle_length(nearest), 1e-9))


def held_out_records(model, loader, device='cpu', precision='fp32', keep=0, max_samples=None):
    """One record per scored sample of ``evaluate_held_out`` (index, success, how the
    detection misses, the quality maxima on and off the labels), and the first ``keep``
    samples for a picture. The model is put in eval mode and restored afterwards."""
    was_training = model.training
    model.eval()
    records, kept = [], []
    try:
        for batch in loader:
            with torch.no_grad(), precision_autocast(device, precision):
                predictions = model(batch['x'].to(device, memory_format=torch.channels_last))
            predictions = [p.float().cpu() for p in predictions]
            quality = predictions[0][:, 0]
            positive = batch['pos'][:, 0] > 0 if 'pos' in batch else None
            count = quality.shape[0] if max_samples is None else \
                min(quality.shape[0], max_samples - len(records))
            for i in range(count):
                # batch_iou_success's steps, one sample at a time, keeping the detection.
                maps = post_process_output(*(p[i] for p in predictions))
                truth = batch['grasps'][i, :int(batch['num_grasps'][i])].cpu().numpy()
                detected = detect_grasps(*maps)
                success = bool(matches_ground_truth(detected, truth))
                record = {'index': int(batch['index'][i]) if 'index' in batch else len(records),
                          'success': success,
                          'miss': detection_errors(detected[0], truth)
                          if detected and len(truth) else None,
                          'q_on_labels': None, 'q_elsewhere': None}
                if positive is not None:
                    if positive[i].any():
                        record['q_on_labels'] = float(quality[i][positive[i]].max())
                    record['q_elsewhere'] = float(quality[i][~positive[i]].max())
                records.append(record)
                if len(kept) < keep:
                    kept.append({'x': batch['x'][i, 0].numpy(), 'quality': maps[0],
                                 'detected': detected, 'grasps': truth, 'success': success})
            if max_samples is not None and len(records) >= max_samples:
                break
    finally:
        model.train(was_training)
    return records, kept


def summarise_records(records):
    """``evaluate_held_out``'s figures from its per-sample records (of one or all ranks)."""
    correct = sum(record['success'] for record in records)
    misses = [record['miss'] for record in records if record['miss'] is not None]
    on_labels = [r['q_on_labels'] for r in records if r['q_on_labels'] is not None]
    off_labels = [r['q_elsewhere'] for r in records if r['q_elsewhere'] is not None]
    return {'correct': int(correct), 'total': len(records),
            'iou_success': correct / len(records) if records else 0.0,
            'q_max_positive': float(np.median(on_labels)) if on_labels else 0.0,
            'q_max_elsewhere': float(np.median(off_labels)) if off_labels else 0.0,
            'detected': len(misses),
            **{name: float(np.median(values)) if misses else None
               for name, values in zip(('centre_error_px', 'angle_error_deg', 'opening_ratio'),
                                       zip(*misses) if misses else ((), (), ()))}}


def evaluate_held_out(model, loader, device='cpu', precision='fp32', keep=0, max_samples=None,
                      gather=None):
    """GG-CNN's IoU success over a loader of GG-CNN batches (dicts with x, grasps, num_grasps
    and, for the quality statistics, pos), with the quality map's reach and how detections miss.

    Returns a dict: correct, total, iou_success, q_max_positive / q_max_elsewhere (medians over
    the samples of the raw quality map's maximum on the target's positive pixels and off them;
    detection needs > 0.2 after smoothing; 0 without ``pos``), detected (samples with a
    detection), centre_error_px / angle_error_deg / opening_ratio (medians over those of
    ``detection_errors`` against the nearest ground truth; None without detections) and, for
    the first ``keep`` samples, the inputs, quality maps, detections and ground truth for a
    picture ('samples'). ``gather`` (a function from this process's list of records to every
    rank's lists) scores a held-out set sharded over ranks as one: every rank gets the figures
    of the union, and a scene that two ranks scored is an error.
    """
    records, kept = held_out_records(model, loader, device, precision, keep, max_samples)
    if gather is not None:
        records = [record for share in gather(records) for record in share]
        indices = [record['index'] for record in records]
        if len(indices) != len(set(indices)):
            raise ValueError("a held-out scene was scored on two ranks")
    return {**summarise_records(records), 'samples': kept}


def target_ceiling(items, sigmas):
    """{sigma: successes} of the items' own target maps (pos, cos, sin, width, as drawn for
    training) under GG-CNN's rule, as they are (sigma 0) and smoothed with a Gaussian of each
    other sigma in pixels: what a perfect network, or a perfect but blurred one, would score."""
    successes = {sigma: 0 for sigma in sigmas}
    for item in items:
        for sigma in sigmas:
            maps = [item[key][0].numpy().astype(np.float64) for key in TARGET_MAPS]
            if sigma:
                maps = [scipy.ndimage.gaussian_filter(m, sigma) for m in maps]
            maps = [torch.from_numpy(m[None, None].astype(np.float32)) for m in maps]
            successes[sigma] += batch_iou_success(maps, item['grasps'][None],
                                                  item['num_grasps'][None])[0]
    return successes


def describe_misses(entry):
    """How an evaluation's detections miss their nearest ground truth (median centre, angle and
    opening errors of ``evaluate_held_out``), or '' when nothing was detected."""
    if not entry['detected']:
        return ''
    return (f"centre {entry['centre_error_px']:.1f} px, angle {entry['angle_error_deg']:.0f} "
            f"deg, opening x{entry['opening_ratio']:.2f}")


def evaluate_iou(model, loader, device='cpu', max_samples=None):
    """(correct, total) of GG-CNN's IoU success over a loader (see ``evaluate_held_out``)."""
    result = evaluate_held_out(model, loader, device, max_samples=max_samples)
    return result['correct'], result['total']
