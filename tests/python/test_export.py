"""Export -> re-read round trips: the folder readers must reproduce the generated samples'
rectangles (up to the integer rounding each format's loader applies) and depth."""
import json
import math
import os

import numpy as np
import pytest
import torch
from PIL import Image

import sgmgrasp

from conftest import MEDIUM_INTRINSICS
from torch_data.dataset import RcStreamDataset, rectangles_from_grasps  # noqa: E402
from torch_data.export import main, resample_nearest  # noqa: E402
from torch_data.folders import (CornellDataset, JacquardDataset,  # noqa: E402
                                load_cornell_rectangles, open_folder, read_depth_tiff)
from torch_data.items import normalise_rgb  # noqa: E402
from torch_data.targets import grasp_to_rectangle  # noqa: E402

SMALL = {**MEDIUM_INTRINSICS, 'sgm.num_disparities': 64}
SEED = 11
COUNT = 2
# centred square of a 320x240 image
TOP, LEFT, SQUARE = 0, 40, 240


def export(tmp_path, *extra, count=COUNT):
    out = str(tmp_path / 'out')
    main(['--out', out, '--count', str(count), '--seed', str(SEED), '--config', json.dumps(SMALL),
          '--no-progress', *extra])
    return out


def reference_samples(count=COUNT, **kwargs):
    """The native samples an export of the same options must have written."""
    dataset = RcStreamDataset(SEED, length=count, config=SMALL, **kwargs)
    return [dataset.native_sample(index)[0] for index in range(count)]


def jacquard_files(out):
    files = sorted(os.path.join(out, '01', name) for name in os.listdir(os.path.join(out, '01'))
                   if name.endswith('_grasps.txt'))
    return [path[:-len('grasps.txt')] for path in files]


def inside_square(grasps):
    return grasps[(grasps['center_x'] >= LEFT) & (grasps['center_x'] < LEFT + SQUARE) &
                  (grasps['center_y'] >= TOP) & (grasps['center_y'] < TOP + SQUARE)]


def test_cornell_export_reproduces_rectangles_depth_and_image(tmp_path, capsys):
    out = export(tmp_path, '--format', 'cornell')
    samples = reference_samples()
    folder = CornellDataset(out, output_size=200)
    assert len(folder) == COUNT
    for index, sample in enumerate(samples):
        stem = os.path.join(out, '01', f'pcd{index:04d}')
        expected = rectangles_from_grasps(sample.grasps)
        assert len(expected) > 0
        np.testing.assert_array_equal(load_cornell_rectangles(stem + 'cpos.txt'), expected)
        # the dataset item is the same rectangles, moved into GG-CNN's crop
        item = folder[index]
        top, left = item['crop_offset'].tolist()
        np.testing.assert_array_equal(item['grasps'].numpy(), expected - [top, left])
        np.testing.assert_array_equal(read_depth_tiff(stem + 'd.tiff'), sample.depth)
        rgb = np.array(Image.open(stem + 'r.png'))
        assert rgb.shape == (240, 320, 3)
        np.testing.assert_array_equal(rgb, np.repeat(np.array(sample.left)[..., None], 3, axis=2))
    record = json.loads(open(os.path.join(out, 'export.json')).read())
    assert record['format'] == 'cornell' and record['depth'] == 'sgm'
    assert record['sample_seeds'] == [s.seed for s in samples]
    assert 'wrote 2 cornell-format samples' in capsys.readouterr().out


def test_gt_depth_option_writes_ground_truth(tmp_path):
    out = export(tmp_path, '--format', 'cornell', '--depth', 'gt', count=1)
    sample = reference_samples(count=1)[0]
    written = read_depth_tiff(os.path.join(out, '01', 'pcd0000d.tiff'))
    np.testing.assert_array_equal(written, sample.depth_gt)
    # SGM depth has unmatched holes (0) where the rendered depth has a surface
    assert np.count_nonzero((written > 0) & (np.array(sample.depth) == 0)) > 0


def test_jacquard_export_at_1024_reads_back_within_rounding(tmp_path):
    # 3 bin scenes: the first has no grasp (bin scenes may keep none after the retries), which
    # must give an empty grasps file that still reads
    out = export(tmp_path, '--format', 'jacquard', '--objects', '1', '3', '--bin', count=3)
    samples = reference_samples(count=3, objects=(1, 3), bin=True)
    stems = jacquard_files(out)
    assert [os.path.basename(s) for s in stems] == [f'{i:04d}_{s.seed:016x}_'
                                                    for i, s in enumerate(samples)]
    folder = JacquardDataset(out, output_size=SQUARE)
    scale = 1024 / SQUARE
    checked = 0
    for index, (sample, stem) in enumerate(zip(samples, stems)):
        for suffix in ('perfect_depth.tiff', 'stereo_depth.tiff', 'mask.png', 'RGB.png'):
            assert Image.open(stem + suffix).size == (1024, 1024), suffix
        crop = np.array(sample.depth)[TOP:TOP + SQUARE, LEFT:LEFT + SQUARE]
        perfect = read_depth_tiff(stem + 'perfect_depth.tiff')
        np.testing.assert_array_equal(perfect, resample_nearest(crop, 1024))
        np.testing.assert_array_equal(read_depth_tiff(stem + 'stereo_depth.tiff'), perfect)
        # every depth pixel written is one of the crop's (nearest-neighbour, no blending)
        assert set(np.unique(perfect)) == set(np.unique(crop))
        mask = np.array(Image.open(stem + 'mask.png'))
        objects = np.array(sample.mask)[TOP:TOP + SQUARE, LEFT:LEFT + SQUARE]
        np.testing.assert_array_equal(mask, resample_nearest(
            np.where((objects > 0) & (objects < 255), 255, 0), 1024))
        # GG-CNN scales the 1024-px corners by output_size / 1024 and truncates: back in the
        # square's own pixels, up to the pixel-centre shift 0.5 * (1 - 1/scale) and truncation
        grasps = inside_square(sample.grasps)
        checked += len(grasps)
        expected = rectangles_from_grasps(grasps) - [TOP, LEFT]
        read = folder[index]['grasps'].numpy()
        assert read.shape == expected.shape
        assert np.all(np.abs(read - expected) <= 1)
        # exact check of the written values against the sample's grasps
        lines = [[float(v) for v in line.split(';')] for line in open(stem + 'grasps.txt')]
        for (x, y, theta, opening, jaw), g in zip(lines, grasps):
            assert x == pytest.approx((g['center_x'] - LEFT + 0.5) * scale - 0.5, abs=1e-3)
            assert y == pytest.approx((g['center_y'] - TOP + 0.5) * scale - 0.5, abs=1e-3)
            assert theta == pytest.approx(-math.degrees(g['angle']), abs=1e-4)
            assert opening == pytest.approx(g['opening'] * scale, rel=1e-6)
            assert jaw == pytest.approx(g['jaw'] * scale, rel=1e-6)
        assert len(lines) == len(grasps)
    assert checked > 0, "no grasp was exported: the test checked nothing"


def test_jacquard_native_side_with_gt_depth_round_trips(tmp_path):
    out = export(tmp_path, '--format', 'jacquard', '--side', '0', '--depth', 'gt')
    samples = reference_samples()
    folder = JacquardDataset(out, output_size=SQUARE)
    for index, (sample, stem) in enumerate(zip(samples, jacquard_files(out))):
        window = (slice(TOP, TOP + SQUARE), slice(LEFT, LEFT + SQUARE))
        np.testing.assert_array_equal(read_depth_tiff(stem + 'perfect_depth.tiff'),
                                      np.array(sample.depth_gt)[window])
        np.testing.assert_array_equal(read_depth_tiff(stem + 'stereo_depth.tiff'),
                                      np.array(sample.depth)[window])
        rgb = np.array(Image.open(stem + 'RGB.png'))
        np.testing.assert_array_equal(rgb[..., 0], np.array(sample.left)[window])
        # scale 1: the reader truncates the exact corners (the -theta round trip is exact to 1e-13)
        grasps = inside_square(sample.grasps)
        exact = np.array([grasp_to_rectangle(float(g['center_y']) - TOP,
                                             float(g['center_x']) - LEFT, float(g['angle']),
                                             float(g['opening']), float(g['jaw']))
                          for g in grasps])
        read = folder[index]['grasps'].numpy()
        np.testing.assert_array_equal(read, np.trunc(exact).astype(np.float32))


def test_dropped_grasps_are_those_centred_outside_the_square(tmp_path):
    out = export(tmp_path, '--format', 'jacquard', '--side', '0', '--objects', '3', '3',
                 count=1)
    sample = reference_samples(count=1, objects=(3, 3))[0]
    written = open(jacquard_files(out)[0] + 'grasps.txt').read().splitlines()
    assert len(written) == len(inside_square(sample.grasps)) <= len(sample.grasps)


def test_progress_bar_is_shown_by_default(tmp_path, capsys):
    main(['--out', str(tmp_path), '--count', '1', '--config', json.dumps(SMALL)])
    assert '1/1' in capsys.readouterr().err


@pytest.mark.parametrize('args,match', [(['--count', '0'], '--count'),
                                        (['--side', '-1'], '--side'),
                                        (['--format', 'voc'], '--format'),
                                        (['--depth', 'lidar'], '--depth'),
                                        (['--objects', '3', '1'], 'objects')])
def test_bad_options_are_rejected(tmp_path, capsys, args, match):
    with pytest.raises(SystemExit):
        main(['--out', str(tmp_path), *args])
    assert match in capsys.readouterr().err


def colour_samples(count, config, **kwargs):
    dataset = RcStreamDataset(SEED, length=count, config=config, **kwargs)
    return [dataset.native_sample(index)[0] for index in range(count)]


def test_colour_cornell_export_of_the_left_camera_keeps_its_depth_and_labels(tmp_path):
    # An rc_visard's colour camera is its left camera: --colour changes the RGB file alone.
    out = export(tmp_path, '--format', 'cornell', '--colour', count=1)
    sample, = colour_samples(1, {**SMALL, 'colour': {'enabled': 1}})
    stem = os.path.join(out, '01', 'pcd0000')
    rgb = np.array(Image.open(stem + 'r.png'))
    np.testing.assert_array_equal(rgb, sample.colour)
    assert rgb.shape == (240, 320, 3) and not np.array_equal(rgb[..., 0], rgb[..., 1])
    np.testing.assert_array_equal(read_depth_tiff(stem + 'd.tiff'), sample.depth)
    np.testing.assert_array_equal(load_cornell_rectangles(stem + 'cpos.txt'),
                                  rectangles_from_grasps(sample.grasps))
    assert json.loads(open(os.path.join(out, 'export.json')).read())['colour'] is True


# A separate colour camera, 15 mm beside the left one, of its own size and focal length.
COLOUR_CAMERA = {'width': 400, 'height': 300, 'focal_px': 300.0, 'cx': 199.5, 'cy': 149.5,
                 'offset_x_m': 0.015}


def test_colour_jacquard_export_is_all_in_the_colour_cameras_frame(tmp_path):
    config = {**SMALL, 'colour': COLOUR_CAMERA}
    out = str(tmp_path / 'out')
    main(['--out', out, '--count', '2', '--seed', str(SEED), '--config', json.dumps(config),
          '--sensor', 'realsense_d435', '--format', 'jacquard', '--side', '0', '--colour',
          '--no-progress'])
    samples = colour_samples(2, {**config, 'colour': {**COLOUR_CAMERA, 'enabled': 1}},
                             sensor='realsense_d435')
    top, left, side = 0, 50, 300   # the centred square of 400 x 300
    window = (slice(top, top + side), slice(left, left + side))
    on_objects = []
    for sample, stem in zip(samples, jacquard_files(out)):
        np.testing.assert_array_equal(np.array(Image.open(stem + 'RGB.png')), sample.colour[window])
        np.testing.assert_array_equal(read_depth_tiff(stem + 'perfect_depth.tiff'),
                                      sample.depth_registered[window])
        mask = np.array(Image.open(stem + 'mask.png')) > 0
        # the left mask pulled into the colour frame covers the objects the colour camera sees:
        # the pixels its ground-truth depth puts nearer than the support, give or take an edge
        gt = np.asarray(sample.colour_depth_gt)[window]
        assert mask.shape == (side, side) and mask.any()
        assert np.median(gt[mask]) < np.median(gt[~mask & (gt > 0)]) - 0.01
        lines = [[float(v) for v in line.split(';')] for line in open(stem + 'grasps.txt')]
        for x, y, *_ in lines:
            assert 0 <= x < side and 0 <= y < side
            on_objects.append(mask[int(round(y)), int(round(x))])
    # the grasps moved into the colour image are centred on the objects there
    assert len(on_objects) >= 5 and np.mean(on_objects) > 0.9


def test_colour_export_of_a_sample_without_the_colour_camera_is_an_error(tmp_path):
    from torch_data.export import write_cornell_sample
    sample, = reference_samples(count=1)
    with pytest.raises(sgmgrasp.SgmGraspError, match='colour.enabled is 0'):
        write_cornell_sample(sample, str(tmp_path), 0, colour=True)


@pytest.mark.parametrize('fmt', ['cornell', 'jacquard'])
def test_folder_readers_give_rgbd_items_of_a_colour_export(tmp_path, fmt):
    out = export(tmp_path, '--format', fmt, '--colour', '--side', '0', count=1)
    depth, rgbd = (open_folder(out, fmt, 200, inputs=inputs)[0] for inputs in ('depth', 'rgbd'))
    rgb = open_folder(out, fmt, 200, inputs='rgb')[0]
    assert rgbd['x'].shape == (4, 200, 200) and rgb['x'].shape == (3, 200, 200)
    assert torch.equal(rgbd['x'][:1], depth['x']) and torch.equal(rgbd['x'][1:], rgb['x'])
    for name in ('pos', 'grasps', 'crop_offset'):
        assert torch.equal(rgbd[name], depth[name])
    # GG-CNN's include_rgb: the image cut as the depth, scaled to [0, 1], its mean subtracted
    assert abs(float(rgb['x'].mean())) < 1e-5 and float(rgb['x'].std()) > 0.02
    if fmt == 'cornell':
        top, left = depth['crop_offset'].tolist()
        image = np.array(Image.open(os.path.join(out, '01', 'pcd0000r.png')))[top:top + 200, left:left + 200]
        np.testing.assert_allclose(rgb['x'].numpy(), normalise_rgb(image), atol=1e-6)
    with pytest.raises(ValueError, match='inputs'):
        open_folder(out, fmt, 200, inputs='ir')


def test_iou_benchmark_trains_rgbd_on_a_colour_export_and_scores_it_again(tmp_path, capsys):
    from torch_data import iou_benchmark as benchmark
    out = export(tmp_path, '--format', 'cornell', '--colour', count=3)
    common = ['--test-dir', out, '--format', 'cornell', '--crop', '96', '--workers', '0',
              '--no-progress']
    results = benchmark.main(['--train-dir', out, '--inputs', 'rgbd', '--batches-per-epoch',
                              '2', '--batch-size', '2', '--val-samples', '2', *common,
                              '--out', str(tmp_path / 'trained')])
    assert results[0]['total'] == 3
    last = sorted((tmp_path / 'trained' / 'cpu_run1').glob('epoch_*_statedict.pt'))[-1]
    assert torch.load(last, weights_only=True)['conv1.weight'].shape[1] == 4
    # --load reads what the network takes from it: the RGB-D items again, the same count
    reloaded = benchmark.main(['--load', str(last), *common, '--out', str(tmp_path / 'loaded')])
    assert (reloaded[0]['correct'], reloaded[0]['total']) == (results[0]['correct'], 3)
