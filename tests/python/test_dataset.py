import hashlib
import os
import pickle
import struct

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

import sgmgrasp

from conftest import TINY_CONFIG
from torch_data.dataset import RcStreamDataset  # noqa: E402
from torch_data.items import ColourFrame, normalise_depth  # noqa: E402
from torch_data.splits import family_split, sample_seed  # noqa: E402
from torch_data.sharding import shard_indices  # noqa: E402
from torch_data.targets import draw_targets, polygon, resample_square  # noqa: E402

# Small images keep generation fast on the shared CPUs.
SMALL = TINY_CONFIG
CROP = 96


def small_dataset(**kwargs):
    kwargs.setdefault('length', 6)
    kwargs.setdefault('crop', CROP)
    kwargs.setdefault('config', SMALL)
    return RcStreamDataset(7, **kwargs)


def collect(loader):
    """index -> sample dict (batch_size=None loaders yield single samples)."""
    out = {}
    for item in loader:
        index = int(item['index'])
        assert index not in out, f"index {index} produced twice"
        out[index] = item
    return out


def test_sample_seed_is_documented_hash_and_splits_differ():
    # torch_data.splits' documented recipe, recomputed here: blake2b of the five little-endian words.
    for seed, split, tag, index, epoch, attempt in ((1, 'train', 0, 5, 0, 0), (7, 'test', 1, 3, 2, 1)):
        digest = hashlib.blake2b(struct.pack('<5Q', seed, tag, epoch, index, attempt), digest_size=8,
                                 person=b'sgmgrasp.sample').digest()
        assert sample_seed(seed, split, index, epoch=epoch, attempt=attempt) == \
            int.from_bytes(digest, 'little')
    assert sample_seed(1, 'train', 5) == sample_seed(1, 'train', 5)
    seeds = {sample_seed(1, split, i) for split in ('train', 'test') for i in range(100)}
    assert len(seeds) == 200
    assert sample_seed(1, 'train', 5, epoch=1) != sample_seed(1, 'train', 5)
    with pytest.raises(ValueError, match="split"):
        sample_seed(1, 'val', 0)


def test_family_split_holds_out_ten_covering_categories():
    categories = sgmgrasp.family_categories()[:sgmgrasp.SHAPE_FAMILY_COUNT]
    for run in range(3):
        train, test = family_split(run)
        assert len(test) == 10 and len(train) == sgmgrasp.SHAPE_FAMILY_COUNT - 10
        assert sorted(train + test) == list(range(sgmgrasp.SHAPE_FAMILY_COUNT))  # never the random family
        assert len({categories[f] for f in test}) == min(10, len(set(categories)))
    assert family_split(0) != family_split(1)


def test_item_layout_and_repr():
    dataset = small_dataset(max_grasps=32)
    item = dataset.get(0)
    for name in ('x', 'pos', 'cos', 'sin', 'width'):
        assert item[name].shape == (1, CROP, CROP) and item[name].dtype == torch.float32
    assert item['grasps'].shape == (32, 4, 2)
    assert 0 < int(item['num_grasps']) <= 32
    assert torch.all(item['grasps'][int(item['num_grasps']):] == 0)
    text = repr(dataset)
    assert 'RcStreamDataset(' in text and 'crop=96' in text and "split='train'" in text


def test_depth_normalised_over_valid_pixels_only():
    dataset = small_dataset(output='full')
    item = dataset.get(1)
    top, left = item['crop_offset'].tolist()
    raw = item['depth'][top:top + CROP, left:left + CROP].numpy()
    x = item['x'][0].numpy()
    assert np.all(x[raw == 0] == 0)
    valid = raw > 0
    np.testing.assert_allclose(x[valid], np.clip(raw[valid] - raw[valid].mean(), -1, 1),
                               atol=1e-6)


def test_target_maps_agree_with_rectangles():
    dataset = small_dataset(max_grasps=256)
    for index in range(3):
        item = dataset.get(index)
        rects = item['grasps'][:int(item['num_grasps'])].numpy().astype(np.float64)
        # Every labelled pixel carries the angle and opening of one of the rectangles, by
        # GG-CNN's definition (cos 2a, sin 2a, length / 150 px with a = atan2(-drow, dcol) of
        # the opening edge p0 -> p1), and the background holds GG-CNN's constants.
        edge = rects[:, 1] - rects[:, 0]
        angle = np.arctan2(-edge[:, 0], edge[:, 1])
        per_rect = np.stack([np.cos(2 * angle), np.sin(2 * angle),
                             np.hypot(edge[:, 0], edge[:, 1]) / 150.0], axis=1)
        labelled = item['pos'][0].numpy() > 0
        assert labelled.any()
        per_pixel = np.stack([item[k][0].numpy()[labelled] for k in ('cos', 'sin', 'width')], axis=1)
        distance = np.abs(per_pixel[:, None, :] - per_rect[None, :, :]).max(axis=2).min(axis=1)
        assert distance.max() < 1e-5, f"a labelled pixel matches no rectangle ({distance.max():.2e})"
        assert np.all(item['pos'][0].numpy()[labelled] <= 1)
        for name, background in (('pos', 0), ('cos', 1), ('sin', 0), ('width', 0)):
            assert np.all(item[name][0].numpy()[~labelled] == background), name
        # every positive pixel lies in some full ground-truth rectangle, give or take the one
        # pixel GG-CNN's truncated integer centre can shift the centre third by
        covered = np.zeros((CROP + 2, CROP + 2), dtype=bool)
        for rect in rects:
            rr, cc = polygon(rect[:, 0], rect[:, 1], (CROP, CROP))
            for dr in (0, 1, 2):
                for dc in (0, 1, 2):
                    covered[rr + dr, cc + dc] = True
        assert np.all(covered[1:-1, 1:-1][item['pos'][0].numpy() == 1])


def test_quality_floor_grades_pos_by_score_rank_and_keeps_the_rest():
    for best_last in (False, True):
        binary = small_dataset(max_grasps=256, best_last=best_last)
        graded = small_dataset(max_grasps=256, best_last=best_last, quality_floor=0.25)
        for index in range(3):
            plain, item = binary.get(index), graded.get(index)
            for name in ('x', 'cos', 'sin', 'width', 'grasps', 'num_grasps'):
                assert torch.equal(item[name], plain[name]), name
            np.testing.assert_array_equal(item['pos'] > 0, plain['pos'] > 0)
            # the maps drawn by hand: the binding lists the best first, quality by rank
            rects = item['grasps'][:int(item['num_grasps'])].numpy().astype(np.float64)
            quality = 1.0 - 0.75 * np.arange(len(rects)) / max(len(rects) - 1, 1)
            order = slice(None, None, -1) if best_last else slice(None)
            expected = draw_targets(rects[order], (CROP, CROP), quality[order])[0]
            np.testing.assert_array_equal(item['pos'][0].numpy(), expected)
            labelled = item['pos'][plain['pos'] > 0]
            assert labelled.min() >= 0.25 and labelled.max() <= 1.0


def test_zoom_resamples_a_larger_or_smaller_window_and_scales_the_rectangles():
    height = SMALL['height']
    # Zoomed out to the image's height: the crop covers the window an unzoomed crop of that
    # side covers, resampled to CROP pixels, and every rectangle shrinks by the same factor.
    wide = small_dataset(crop=height, max_grasps=256)
    zoomed = small_dataset(zoom=(CROP / height, CROP / height), max_grasps=256)
    for index in range(3):
        plain = wide.get(index)
        item, sample = zoomed.get_with_sample(index)
        assert item['x'].shape == (1, CROP, CROP)
        assert torch.equal(item['crop_offset'], plain['crop_offset'])
        count = int(plain['num_grasps'])
        assert int(item['num_grasps']) == count > 0
        np.testing.assert_allclose(item['grasps'][:count].numpy(),
                                   plain['grasps'][:count].numpy() * (CROP / height), atol=1e-4)
        top, left = (int(v) for v in item['crop_offset'])
        window = np.array(sample.depth, dtype=np.float32)[top:top + height, left:left + height]
        np.testing.assert_array_equal(item['x'][0].numpy() != 0,
                                      resample_square(window, CROP) > 0)
        rects = plain['grasps'][:count].numpy().astype(np.float64) * (CROP / height)
        np.testing.assert_array_equal(item['pos'][0].numpy(),
                                      draw_targets(rects, (CROP, CROP))[0])
    # A zoom range draws one factor per item from its seed: the same items every time, of
    # more than one window size, each cropped to CROP pixels.
    ranged = small_dataset(zoom=(0.8, 2.0), length=12)
    again = small_dataset(zoom=(0.8, 2.0), length=12)
    extents = set()
    for index in range(12):
        item = ranged.get(index)
        assert item['x'].shape == (1, CROP, CROP)
        assert torch.equal(item['x'], again.get(index)['x'])
        count = int(item['num_grasps'])
        edges = item['grasps'][:count, 1] - item['grasps'][:count, 0]
        extents.add(round(float(torch.linalg.norm(edges, dim=1).max()), 3))
    assert len(extents) > 1


def test_same_samples_with_0_1_2_workers():
    dataset = small_dataset()
    reference = collect(DataLoader(dataset, batch_size=None, num_workers=0))
    assert sorted(reference) == list(range(6))
    for workers in (1, 2):
        other = collect(DataLoader(dataset, batch_size=None, num_workers=workers))
        assert sorted(other) == sorted(reference)
        for index, item in reference.items():
            for key in ('x', 'pos', 'cos', 'sin', 'width', 'grasps'):
                assert torch.equal(item[key], other[index][key]), (workers, index, key)


@pytest.mark.parametrize("world,workers", [(2, 2), (3, 1)])
def test_simulated_ranks_times_workers_partition_the_indices(monkeypatch, world, workers):
    dataset = small_dataset(length=7)
    seen = []
    for rank in range(world):
        monkeypatch.setenv('RANK', str(rank))
        monkeypatch.setenv('WORLD_SIZE', str(world))
        loader = DataLoader(dataset, batch_size=None, num_workers=workers)
        indices = [int(item['index']) for item in loader]
        assert len(indices) == len(dataset)
        seen += indices
    assert sorted(seen) == list(range(7))


def test_shard_indices_partition_endless_prefix():
    shards = [shard_indices(g, 4) for g in range(4)]
    prefix = sorted(next(s) for s in shards for _ in range(5))
    assert prefix == list(range(20))
    with pytest.raises(ValueError, match="global_id"):
        shard_indices(4, 4)


def test_splits_use_disjoint_families():
    train = small_dataset(output='full', length=3)
    test = small_dataset(output='full', length=3, split='test')
    assert set(train.families).isdisjoint(test.families)
    for dataset, allowed in ((train, set(train.families)), (test, set(test.test_families))):
        for index in range(3):
            item = dataset.get(index)
            families = item['object_family'][:int(item['num_objects'])].tolist()
            assert families and set(families) <= allowed


def test_set_epoch_changes_endless_stream_only():
    endless = small_dataset(length=None)
    first = endless.get(0)['x']
    endless.set_epoch(1)
    assert not torch.equal(first, endless.get(0)['x'])
    endless.set_epoch(0)
    assert torch.equal(first, endless.get(0)['x'])
    fixed = small_dataset()
    before = fixed.get(0)['x']
    fixed.set_epoch(3)
    assert torch.equal(before, fixed.get(0)['x'])


def test_endless_stream_is_sharded_without_duplicates():
    loader = DataLoader(small_dataset(length=None), batch_size=None, num_workers=2)
    indices = []
    for item in loader:
        indices.append(int(item['index']))
        if len(indices) == 6:
            break
    assert sorted(indices) == list(range(6))


def test_pickles_without_native_handle_and_spawn_works():
    dataset = small_dataset(length=2)
    dataset.get(0)                               # creates the native generator in this process
    clone = pickle.loads(pickle.dumps(dataset))
    assert torch.equal(clone.get(1)['x'], dataset.get(1)['x'])
    loader = DataLoader(dataset, batch_size=None, num_workers=1, multiprocessing_context='spawn')
    assert sorted(collect(loader)) == [0, 1]


# A GPU user's loader: pin_memory=True is what this test is about, so torch's note that a
# CPU-only machine cannot pin is expected here.
@pytest.mark.filterwarnings("ignore:'pin_memory' argument is set as true but no accelerator")
def test_pinned_persistent_loader_runs_two_epochs():
    loader = DataLoader(small_dataset(length=4), batch_size=2, num_workers=2, pin_memory=True,
                        persistent_workers=True)
    epochs = [sorted(i for batch in loader for i in batch['index'].tolist()) for _ in range(2)]
    assert epochs == [[0, 1, 2, 3]] * 2


def test_full_output_has_images_and_geometry():
    item = small_dataset(output='full', objects=(1, 2)).get(0)
    height, width = SMALL['height'], SMALL['width']
    for name in ('left', 'right', 'depth', 'depth_gt', 'disparity', 'mask'):
        assert item[name].shape == (height, width), name
    assert item['left'].dtype == torch.uint8 and item['mask'].dtype == torch.uint8
    assert item['camera_pose'].shape == (4, 4)
    assert item['object_pose_camera'].shape == (2, 4, 4)
    assert item['intrinsics']['width'] == width


@pytest.mark.parametrize("kwargs,match", [
    ({'crop_mode': 'middle'}, "crop_mode"), ({'output': 'rgb'}, "output"),
    ({'split': 'val'}, "split"), ({'objects': (2, 1)}, "objects"), ({'crop': 0}, "crop"),
    ({'test_families': [49]}, "test_families"), ({'max_grasps': 0}, "max_grasps"),
    ({'quality_floor': 0.0}, "quality_floor"), ({'quality_floor': 1.5}, "quality_floor"),
    ({'zoom': (0.0, 1.0)}, "zoom"), ({'zoom': (1.2, 1.0)}, "zoom"), ({'zoom': (1.0, 9.0)}, "zoom"),
    ({'zoom': 1.0}, "zoom"), ({'zoom': (0.8, 1.0, 1.2)}, "zoom"),
    ({'inputs': 'rgb-d'}, "inputs"), ({'inputs': 'RGBD'}, "inputs"),
])
def test_bad_arguments_are_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        small_dataset(**kwargs)


@pytest.mark.parametrize("mode", ['center', 'random', 'objects'])
def test_crop_larger_than_image_is_an_error(mode):
    with pytest.raises(ValueError, match="crop=121"):
        small_dataset(crop=121, crop_mode=mode).get(0)


def test_random_and_object_crops_stay_inside_image():
    for mode in ('random', 'objects'):
        dataset = small_dataset(crop_mode=mode, length=3)
        for index in range(3):
            top, left = dataset.get(index)['crop_offset'].tolist()
            assert 0 <= top <= SMALL['height'] - CROP and 0 <= left <= SMALL['width'] - CROP


def test_cornell_export_round_trips_through_the_folder_reader(tmp_path):
    from torch_data.export import export_cornell
    from torch_data.folders import CornellDataset
    files = export_cornell(small_dataset(length=1), str(tmp_path), 1)
    assert [os.path.basename(f) for f in files] == ['pcd0000cpos.txt']
    folder = CornellDataset(str(tmp_path), output_size=CROP)
    for index in range(1):
        # a fresh dataset, so the comparison does not depend on generation history
        ours, theirs = small_dataset(length=1, max_grasps=256).get(index), folder[index]
        count = int(ours['num_grasps'])
        assert int(theirs['num_grasps']) == count
        np.testing.assert_array_equal(theirs['grasps'].numpy(), ours['grasps'][:count].numpy())
        assert torch.equal(theirs['crop_offset'], ours['crop_offset'])
        assert torch.equal(theirs['x'], ours['x'])
        assert torch.equal(theirs['pos'], ours['pos'])


def test_views_per_scene_groups_consecutive_indices_into_one_scene():
    assert sample_seed(0, 'train', 5) == sample_seed(0, 'train', 5, views_per_scene=1)
    seeds = [sample_seed(3, 'train', i, views_per_scene=4) for i in range(8)]
    assert [s // 4 for s in seeds[:4]] == [seeds[0] // 4] * 4, "indices 0..3 share a scene"
    assert [s % 4 for s in seeds[:4]] == [0, 1, 2, 3], "and differ in viewpoint"
    assert seeds[4] // 4 != seeds[0] // 4
    ds = RcStreamDataset(3, views_per_scene=4, output='full', require_grasps=False, crop=CROP, config=SMALL)
    a, b = ds.native_sample(0)[0], ds.native_sample(1)[0]
    np.testing.assert_allclose(a.objects[0]['pose_world'], b.objects[0]['pose_world'])
    assert not np.allclose(a.camera_pose, b.camera_pose)


def test_sources_mix_training_families_with_random_objects():
    ds = small_dataset(length=6, output='full', objects=(2, 2), sources={'families': 1, 'random': 1})
    families = torch.cat([item['object_family'] for item in ds]).tolist()
    train, _ = family_split(0)
    assert sgmgrasp.RANDOM_FAMILY in families
    assert any(f in train for f in families)
    assert all(f in train or f == sgmgrasp.RANDOM_FAMILY for f in families)
    again = small_dataset(length=6, output='full', objects=(2, 2), sources={'families': 1, 'random': 1})
    for a, b in zip(ds, again):
        assert torch.equal(a['depth'], b['depth'])
    plain = small_dataset(length=2, output='full')
    families_only = small_dataset(length=2, output='full', sources={'families': 1})
    for a, b in zip(plain, families_only):   # the same objects through the mixed source
        assert torch.equal(a['object_family'], b['object_family'])


@pytest.mark.parametrize("kwargs,match", [
    ({'sources': {'random': 1}, 'split': 'test'}, "training source"),
    ({'sources': {'families': 0}}, "positive"),
    ({'sources': {'shapes': 1}}, "unknown source 'shapes'"),
    ({'sources': {'random': -1}}, r"sources\['random'\]"),
    ({'sources': {'meshes': 1}}, "needs mesh_dirs"),
    ({'mesh_dirs': '/tmp'}, "mesh_dirs needs sources"),
    ({'sources': {'families': 1}, 'mesh_dirs': '/tmp'}, "sources\\['meshes'\\] is 0"),
])
def test_bad_sources_are_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        small_dataset(**kwargs)


def first_attempt(dataset, index):
    return sample_seed(dataset.seed, dataset.split, index, 0, 0, dataset.views_per_scene)


def test_discarded_views_are_skipped_and_items_keep_their_bytes(monkeypatch):
    """With require_grasps the library neither shades nor matches views without grasps; the
    items are those of a dataset that renders and matches every view, and an item whose every
    attempt lacks grasps still gets its depth."""
    import torch_data.dataset as dataset_module
    dataset = small_dataset(length=12, output='full')
    assert dataset.native_config['skip_views_without_grasps'] == 1
    matching_all = small_dataset(length=12, output='full')
    matching_all.native_config = dict(dataset.native_config, skip_views_without_grasps=0)
    regenerated = 0
    for index in range(12):
        item, other = dataset.get(index), matching_all.get(index)
        for key in ('x', 'pos', 'cos', 'sin', 'width', 'grasps', 'depth', 'disparity', 'left', 'right'):
            assert torch.equal(torch.as_tensor(item[key]), torch.as_tensor(other[key])), (index, key)
        regenerated += dataset.native_sample(index)[1] != first_attempt(dataset, index)
    assert regenerated > 0, "no item here was regenerated: the check needs one"
    assert 'skip_views_without_grasps' not in small_dataset(require_grasps=False).native_config
    # One attempt only: the first item whose first attempt has no grasps keeps it, shaded and
    # matched.
    monkeypatch.setattr(dataset_module, 'MAX_ATTEMPTS', 1)
    with sgmgrasp.Generator(dataset.native_config) as generator:
        index = next(i for i in range(40)
                     if len(generator.generate(first_attempt(dataset, i)).grasps) == 0)
    dataset = small_dataset(length=40)
    sample, seed = dataset.native_sample(index)
    assert len(sample.grasps) == 0 and seed == first_attempt(dataset, index)
    assert sample.depth.shape == (120, 160) and sample.left.shape == (120, 160)
    assert torch.isfinite(dataset.get(index)['x']).all()


def test_random_crops_of_a_zoomed_window_reach_every_part_of_the_image():
    # Zoomed in 2x, the window is CROP / 2 pixels: its top-left corner is uniform over
    # [0, 120 - 48] x [0, 160 - 48]. Drawn for the unzoomed side instead, the corners would
    # stay within [24, 48] x [24, 88].
    height, width, window = SMALL['height'], SMALL['width'], CROP // 2
    zoomed = small_dataset(crop_mode='random', zoom=(2.0, 2.0), length=16)
    offsets = np.array([zoomed.get(i)['crop_offset'].tolist() for i in range(16)])
    assert offsets.min() >= 0
    assert offsets[:, 0].max() <= height - window and offsets[:, 1].max() <= width - window
    assert np.ptp(offsets[:, 0]) > 30 and np.ptp(offsets[:, 1]) > 70


def test_cached_samples_leave_the_dataset_they_read_as_it_was():
    from torch_data.cache import CachedSamples
    stream = small_dataset(length=None)
    cached = CachedSamples(stream, 3, workers=0, progress=False)
    assert stream.length is None and len(cached) == 3
    again = CachedSamples(stream, 3, workers=0, progress=False)
    assert again.pool_hash == cached.pool_hash and len(cached.pool_hash) == 64
    other = CachedSamples(small_dataset(length=None, crop=64), 3, workers=0, progress=False)
    assert other.pool_hash != cached.pool_hash


@pytest.mark.parametrize('workers', [0, 2])
def test_a_resumed_stream_continues_where_its_loader_stood(workers):
    from torch_data.cache import make_loader
    stream = small_dataset(length=None)
    loader = iter(make_loader(stream, 2, workers))
    whole = [next(loader)['index'].tolist() for _ in range(7)]
    seen = [i for batch in whole for i in batch]
    assert len(set(seen)) == 14
    resumed = iter(make_loader(stream.resumed_at(3, 2), 2, workers))
    assert [next(resumed)['index'].tolist() for _ in range(4)] == whole[3:]
    with pytest.raises(ValueError, match='batch_size'):
        stream.resumed_at(3, 0)


def _item_bytes(item):
    """key -> (dtype, shape, raw bytes) of every field, to compare items bit for bit."""
    out = {}
    for key, value in item.items():
        if isinstance(value, torch.Tensor):
            value = value.contiguous().numpy()
        value = np.asarray(value)
        out[key] = (str(value.dtype), value.shape, value.tobytes())
    return out


def test_fork_workers_after_a_threaded_parent_give_the_parents_items():
    # The parent generates on two threads first, so the worker pool (and Embree's threads)
    # exist when the DataLoader forks its workers: each child must get a pool of its own and
    # make the same bytes as the parent.
    parent = sgmgrasp.Generator({**TINY_CONFIG, 'threads': 2})
    try:
        for seed in (1, 2):
            parent.generate(seed)
        dataset = small_dataset(length=4)
        reference = {index: _item_bytes(dataset.get(index)) for index in range(len(dataset))}
        loader = DataLoader(dataset, batch_size=None, num_workers=2, multiprocessing_context='fork',
                            timeout=300)
        forked = collect(loader)
        parent.generate(3)                       # the parent's pool still works after the forks
    finally:
        parent.close()
    assert sorted(forked) == sorted(reference)
    for index, item in forked.items():
        assert _item_bytes(item) == reference[index], index


def test_rgbd_items_of_the_left_camera_stack_the_depth_item_and_its_colour():
    # An rc_visard's colour camera is its left camera: the RGB-D item is the depth item with the
    # colour image (GG-CNN's normalisation) behind its depth channel, with the same labels.
    depth_items = small_dataset(length=2)
    rgbd_items = small_dataset(length=2, inputs='rgbd', output='full')
    rgb_items = small_dataset(length=2, inputs='rgb')
    assert "inputs='rgbd'" in repr(rgbd_items) and 'inputs' not in repr(depth_items)
    for index in range(2):
        depth, rgbd, rgb = depth_items.get(index), rgbd_items.get(index), rgb_items.get(index)
        assert rgbd['x'].shape == (4, CROP, CROP) and rgb['x'].shape == (3, CROP, CROP)
        assert torch.equal(rgbd['x'][:1], depth['x'])
        assert torch.equal(rgbd['x'][1:], rgb['x'])
        for name in ('pos', 'cos', 'sin', 'width', 'grasps', 'num_grasps', 'crop_offset'):
            assert torch.equal(rgbd[name], depth[name]), name
        top, left = rgbd['crop_offset'].tolist()
        colour = rgbd['colour'][top:top + CROP, left:left + CROP].numpy().astype(np.float64) / 255
        np.testing.assert_allclose(rgb['x'].numpy(), (colour - colour.mean()).transpose(2, 0, 1),
                                   atol=1e-5)
        assert rgbd['colour'].shape == (SMALL['height'], SMALL['width'], 3)
        # the colour image is an image of the scene, not a flat fill
        assert colour.std() > 0.02


def test_rgbd_items_of_a_separate_colour_camera_carry_labels_moved_into_its_image():
    # A D435's colour camera sits 15 mm beside its left camera with its own intrinsics: a grasp
    # centre moved into the colour image sees, in the registered depth, the surface the left
    # camera's depth sees at the grasp centre.
    # (at 320 x 240: the D435's wide view leaves a 160 x 120 image too few matched pixels)
    config = {'width': 320, 'height': 240, 'focal_px': 200.0, 'cx': 159.5, 'cy': 119.5,
              'sgm': {'num_disparities': 64},
              'colour': {'width': 200, 'height': 150, 'focal_px': 125.0, 'cx': 99.5, 'cy': 74.5,
                         'offset_x_m': 0.015}}
    dataset = RcStreamDataset(7, length=4, crop=CROP, sensor='realsense_d435', inputs='rgbd',
                              objects=(1, 3), output='full', config=config)
    differences = []
    for index in range(4):
        item = dataset.get(index)
        assert item['x'].shape == (4, CROP, CROP)
        assert item['colour'].shape == (150, 200, 3) and item['depth_registered'].shape == (150, 200)
        assert torch.equal(item['x'][0], torch.from_numpy(normalise_depth(resample_square(
            item['depth_registered'].numpy()[_window(item)], CROP))))
        sample, _ = dataset.native_sample(index)
        frame = ColourFrame(sample)
        assert not frame.identity
        left_depth, registered = np.asarray(sample.depth), np.asarray(sample.depth_registered)
        moved = frame.rectangles(sample.grasps)
        assert len(moved) == len(sample.grasps)
        for grasp, rect in zip(sample.grasps, moved):
            row, col = int(round(grasp['center_y'])), int(round(grasp['center_x']))
            colour_row, colour_col = np.round(rect.mean(axis=0)).astype(int)
            if not (0 <= colour_row < 150 and 0 <= colour_col < 200):
                continue
            seen, there = left_depth[row, col], registered[colour_row, colour_col]
            if seen > 0 and there > 0:
                differences.append(abs(float(seen) - float(there)))
    assert len(differences) >= 5
    # the median point lands on its own surface (a pixel's slope and the matcher's noise apart)
    assert np.median(differences) < 0.003, differences


def _window(item):
    top, left = item['crop_offset'].tolist()
    return slice(top, top + CROP), slice(left, left + CROP)


def test_items_do_not_depend_on_numpys_vector_math(monkeypatch):
    # numpy's own sin, cos, arctan2 (and exp, log, ...) give other last bits on CPUs with
    # AVX-512 (numpy#23523): an item must come out the same whichever numpy computes them.
    from torch_data.cache import CachedSamples
    dataset = small_dataset(objects=(1, 3), length=4)
    expected = [CachedSamples.item_digest(dataset.get(index)) for index in range(4)]
    for name in ('sin', 'cos', 'tan', 'arcsin', 'arccos', 'arctan', 'arctan2', 'exp', 'log', 'power'):
        function = getattr(np, name)
        monkeypatch.setattr(np, name, lambda *args, _f=function, **kwargs: np.nextafter(_f(*args, **kwargs), np.inf))
    assert [CachedSamples.item_digest(small_dataset(objects=(1, 3), length=4).get(index))
            for index in range(4)] == expected
