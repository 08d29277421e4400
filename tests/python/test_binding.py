"""The cffi binding: zero-copy views, error mapping, lifetimes, the matcher on its own."""
import gc

import numpy as np
import pytest
from conftest import SMALL_CONFIG

import sgmgrasp


@pytest.fixture(scope="module")
def gen():
    with sgmgrasp.Generator(SMALL_CONFIG) as g:
        yield g


def test_version_and_families():
    assert sgmgrasp.version() == sgmgrasp.__version__
    names = sgmgrasp.family_names()
    assert len(names) == len(set(names)) == sgmgrasp.FAMILY_COUNT
    # The shape families first, the random objects after them: the ids family splits divide.
    shapes = sgmgrasp.SHAPE_FAMILY_COUNT
    categories = sgmgrasp.family_categories()
    assert set(categories[:shapes]) == {"thin", "spherical", "cylindrical", "polyhedral", "bulky", "tool"}
    assert names.index("random_convex") == sgmgrasp.RANDOM_FAMILY == shapes == sgmgrasp.FAMILY_COUNT - 1
    assert categories[sgmgrasp.RANDOM_FAMILY] == "random"


# Each preset's stereo head as its maker states it (docs/sensor.md, "Presets"): image size,
# baseline, and the horizontal field of view, which the datasheets give within a tolerance.
PRESETS = {
    "rc_visard65": ((640, 480), 0.065, (59.0, 63.0)),
    "rc_visard160": ((640, 480), 0.16, (59.0, 63.0)),
    "realsense_d415": ((1280, 720), 0.055, (63.0, 67.0)),
    "realsense_d435": ((848, 480), 0.050, (84.0, 90.0)),
}


def test_sensor_names_are_the_presets_the_generator_accepts():
    # Each name selects its own stereo head, the dataset's default is one of them, and another
    # name is refused with the names allowed.
    from torch_data.dataset import DEFAULT_SENSOR
    assert DEFAULT_SENSOR in sgmgrasp.SENSORS and set(sgmgrasp.SENSORS) == set(PRESETS)
    for name, ((width, height), baseline, (fov_lo, fov_hi)) in PRESETS.items():
        with sgmgrasp.Generator({"sensor": name, "annotate": 0, "matcher": "none"}) as g:
            sample = g.generate(0)
        k = sample.intrinsics
        assert sample.left.shape == (height, width) and k["baseline"] == pytest.approx(baseline)
        assert (k["cx"], k["cy"]) == ((width - 1) / 2, (height - 1) / 2)
        assert fov_lo <= 2 * np.degrees(np.arctan(width / 2 / k["fx"])) <= fov_hi, name
    with pytest.raises(ValueError, match="sensor.*realsense_d435"):
        sgmgrasp.validate_config({"sensor": "rc_visard"})


def test_a_realsense_preset_sets_the_devices_matcher_and_its_minimum_depth():
    # A 7 x 7 census over 128 disparities: the nearest depth it can match is b f / 128, about
    # 0.17 m for the D435 at 848 x 480 and 0.43 m for the D415 at 1280 x 720 (the datasheets'
    # minimum depths are about 0.2 m and 0.45 m).
    for name, nearest in (("realsense_d435", (0.15, 0.21)), ("realsense_d415", (0.40, 0.46))):
        config = sgmgrasp.validate_config({"sensor": name})
        assert (config["sgm"]["census_width"], config["sgm"]["census_height"]) == (7, 7)
        assert config["sgm"]["num_disparities"] == 128 and config["sgm"]["lr_check"] == 1
        assert nearest[0] <= config["baseline_m"] * config["focal_px"] / 128 <= nearest[1], name
    assert sgmgrasp.validate_config({}) == sgmgrasp.default_config()
    rc = sgmgrasp.validate_config({"sensor": "rc_visard65"})
    assert (rc["sgm"]["census_width"], rc["sgm"]["census_height"]) == (9, 7)  # the library's own default


def test_the_colour_camera_of_each_preset():
    # The RealSense RGB sensor: 1920 x 1080 at 69 x 42 deg, 15 mm beside the left imager, away
    # from the right one; an rc_visard's is its left camera (width 0: the left camera's image).
    for name in ("realsense_d415", "realsense_d435"):
        colour = sgmgrasp.validate_config({"sensor": name, "colour.enabled": 1})["colour"]
        assert (colour["width"], colour["height"]) == (1920, 1080)
        assert 68.0 <= 2 * np.degrees(np.arctan(960 / colour["focal_px"])) <= 70.0
        assert 41.0 <= 2 * np.degrees(np.arctan(540 / colour["focal_px"])) <= 43.0
        assert colour["offset_x_m"] == pytest.approx(-0.015)
    assert sgmgrasp.validate_config({"sensor": "rc_visard160"})["colour"]["width"] == 0


def test_colour_images_zero_copy_and_registered_to_the_left_camera():
    # As an rc_visard colour model: the colour camera is the left camera, so its ground truth is
    # the left camera's and the registered depth the depth, value for value; RGB8 arrives as
    # (H, W, 3) uint8 without a copy.
    with sgmgrasp.Generator(dict(SMALL_CONFIG, colour={"enabled": 1})) as g:
        s = g.generate(6)
    colour = s.colour
    assert colour.shape == (240, 320, 3) and colour.dtype == np.uint8 and not colour.flags.owndata
    np.testing.assert_array_equal(s.colour_depth_gt, s.depth_gt)
    np.testing.assert_array_equal(s.depth_registered, s.depth)
    camera = s.colour_camera
    assert (camera["width"], camera["height"], camera["fx"]) == (320, 240, SMALL_CONFIG["focal_px"])
    assert not camera["position"].any()
    # Off, the same seed gives the same other images, and the colour ones are refused by name.
    with sgmgrasp.Generator(SMALL_CONFIG) as g:
        off = g.generate(6)
    np.testing.assert_array_equal(off.left, s.left)
    with pytest.raises(sgmgrasp.SgmGraspError, match="colour.enabled"):
        off.colour
    with pytest.raises(sgmgrasp.SgmGraspError, match="colour camera"):
        off.colour_camera


def test_a_separate_colour_camera_sees_from_its_own_place():
    # A colour camera of its own 15 mm to the left of the left camera, at twice its resolution:
    # the registered ground truth lands where the colour camera's own ground truth is (the
    # depth differs at occlusion edges only), and a point seen by both moves by f b / z pixels.
    config = dict(SMALL_CONFIG, colour={"enabled": 1, "width": 640, "height": 480, "focal_px": 543.0,
                                        "cx": 319.5, "cy": 239.5, "offset_x_m": -0.015})
    with sgmgrasp.Generator(config) as g:
        s = g.generate(6)
    assert s.colour.shape == (480, 640, 3)
    gt, registered = s.colour_depth_gt, s.depth_registered
    both = (gt > 0) & (registered > 0)
    assert both.mean() > 0.5
    assert np.median(np.abs(registered[both] - gt[both]) / gt[both]) < 0.02


def test_default_config_round_trips():
    d = sgmgrasp.default_config()
    assert "struct_size" not in d
    # The defaults are what a Generator given nothing makes.
    with sgmgrasp.Generator({"annotate": 0, "matcher": "none"}) as g:
        intrinsics = g.generate(0).intrinsics
    assert (intrinsics["width"], intrinsics["height"], intrinsics["fx"]) == (d["width"], d["height"], d["focal_px"])
    # Every key of the defaults is accepted back.
    with sgmgrasp.Generator({k: v for k, v in d.items() if v is not None}):
        pass


def test_arrays_are_zero_copy_read_only_views(gen):
    s = gen.generate(11)
    left = s.left
    assert left.dtype == np.uint8 and left.shape == (240, 320)
    assert not left.flags.writeable
    # Two reads give views of the same native buffer, not copies.
    assert left.__array_interface__["data"][0] == s.left.__array_interface__["data"][0]
    assert np.shares_memory(s.depth, s.depth)
    assert s.depth.dtype == np.float32 and s.depth_gt.dtype == np.float32
    assert s.mask.dtype == np.uint8


def test_views_keep_the_sample_alive(gen):
    depth = gen.generate(12).depth
    expected = depth.copy()
    gc.collect()
    for seed in range(13, 16):
        gen.generate(seed)  # would reuse freed memory if the view did not hold the sample
    gc.collect()
    np.testing.assert_array_equal(depth, expected)


def test_sample_metadata(gen):
    s = gen.generate(21)
    k = s.intrinsics
    assert (k["width"], k["height"], k["fx"]) == (SMALL_CONFIG["width"], SMALL_CONFIG["height"], SMALL_CONFIG["focal_px"])
    assert k["baseline"] == 0.065
    pose = s.camera_pose
    assert pose.shape == (4, 4) and np.allclose(pose[3], [0, 0, 0, 1])
    assert np.allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-9)
    (obj,) = s.objects
    # pose_camera = inverse(camera_pose) @ pose_world
    np.testing.assert_allclose(np.linalg.inv(pose) @ obj["pose_world"], obj["pose_camera"], atol=1e-9)
    assert 0 <= obj["family_id"] < 49 and obj["source"] == "procedural"
    g = s.grasps
    assert g.dtype.names[:3] == ("center_x", "center_y", "angle")
    if len(g):
        assert np.all(g["object"] == 1)
        assert np.all((g["angle"] >= -np.pi / 2) & (g["angle"] < np.pi / 2))
    t = s.timings
    assert t["total"] >= t["render"] > 0


def test_mask_values_are_named():
    with sgmgrasp.Generator(dict(SMALL_CONFIG, use_bin=1)) as g:
        s = g.generate(3)
    mask = s.mask
    # Every mask value is an object instance or one of the two named ones, both present.
    assert set(np.unique(mask)) <= {sgmgrasp.MASK_SUPPORT, sgmgrasp.MASK_BIN, *range(1, len(s.objects) + 1)}
    assert (mask == sgmgrasp.MASK_SUPPORT).any() and (mask == sgmgrasp.MASK_BIN).any()
    np.testing.assert_array_equal(s.object_pixels(), (mask >= 1) & (mask <= len(s.objects)))


def test_sgm_depth_is_bf_over_disparity(gen):
    s = gen.generate(22)
    d, z = s.disparity, s.depth
    valid = d > 0
    assert valid.mean() > 0.5
    np.testing.assert_allclose(z[valid], 0.065 * SMALL_CONFIG["focal_px"] / d[valid], rtol=1e-6)
    assert np.all(z[~valid] == 0)


def test_same_seed_same_bytes_different_seed_differs(gen):
    a, b, c = gen.generate(5), gen.generate(5), gen.generate(6)
    for name in ("left", "right", "depth", "depth_gt", "mask"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.left, c.left)


def test_batch_gives_each_seed_the_bytes_of_generate(gen):
    with sgmgrasp.Generator(dict(SMALL_CONFIG, threads=2)) as two:
        batch = two.generate_batch([9, 4, 9])
        assert two.generate_batch([]) == []
        with pytest.raises(ValueError, match="seed"):
            two.generate_batch([1, -2])
    for seed, sample in zip([9, 4, 9], batch):
        one = gen.generate(seed)
        for name in ("left", "right", "depth", "depth_gt", "mask"):
            np.testing.assert_array_equal(getattr(sample, name), getattr(one, name))
        assert sample.info.seed == seed
    assert not np.array_equal(batch[0].left, batch[1].left)


def test_bad_config_raises_value_error_naming_the_field():
    with pytest.raises(ValueError, match="width") as e:
        sgmgrasp.Generator({"width": 100000})
    assert isinstance(e.value, sgmgrasp.SgmGraspError) and e.value.code == -1
    with pytest.raises(ValueError, match="p2"):
        sgmgrasp.Generator({"sgm.p2": 1, "sgm.p1": 10})
    with pytest.raises(ValueError, match=r"unknown config key 'color' \(did you mean 'colour'\?\)"):
        sgmgrasp.Generator({"color": {"enabled": 1}})
    with pytest.raises(ValueError, match="config key 'colour' takes a dict"):
        sgmgrasp.Generator({"colour": 1})
    with pytest.raises(ValueError, match="sensor"):
        sgmgrasp.Generator({"sensor": "kinect"})
    with pytest.raises(ValueError, match="camera_distance_min"):
        sgmgrasp.Generator({"camera_distance_min": float("nan")})
    with pytest.raises(ValueError, match="seed"):
        sgmgrasp.Generator(SMALL_CONFIG).generate(-1)


def test_missing_mesh_dir_raises_os_error(tmp_path):
    with pytest.raises(OSError, match="does-not-exist"):
        sgmgrasp.Generator({"object_source": "mesh_dir", "mesh_dir": str(tmp_path / "does-not-exist")})
    (tmp_path / "broken.obj").write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")
    with pytest.raises(OSError, match="broken.obj"):
        sgmgrasp.Generator({"object_source": "mesh_dir", "mesh_dir": str(tmp_path)})


def test_mesh_dir_objects(tmp_path):
    # A 4 x 3 x 2 cm box written as OBJ (metres).
    v = [(x, y, z) for z in (-0.01, 0.01) for y in (-0.015, 0.015) for x in (-0.02, 0.02)]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    lines = [f"v {x} {y} {z}" for x, y, z in v] + [f"f {a} {b} {c} {d}" for a, b, c, d in faces]
    (tmp_path / "box.obj").write_text("\n".join(lines) + "\n")
    with sgmgrasp.Generator({**SMALL_CONFIG, "object_source": "mesh_dir", "mesh_dir": str(tmp_path)}) as g:
        assert g.mesh_count == 1
        s = g.generate(3)
        assert s.objects[0]["triangle_count"] == 12
        assert (s.mask == 1).sum() > 30


def test_close_is_idempotent_and_blocks_use():
    g = sgmgrasp.Generator(SMALL_CONFIG)
    g.close()
    g.close()
    with pytest.raises(ValueError):
        g.generate(1)


def test_matcher_on_a_user_pair():
    rng = np.random.default_rng(0)
    texture = rng.integers(0, 256, size=(60, 140), dtype=np.uint8)
    left, right = texture[:, 20:120], texture[:, 32:132]  # right = left shifted by 12 px
    with sgmgrasp.Matcher({"sgm": {"num_disparities": 32}}) as m:
        disparity, confidence = m.compute(left, right, confidence=True)
    assert disparity.shape == left.shape and disparity.dtype == np.float32
    inner = disparity[5:-5, 40:-5]
    assert (np.abs(inner - 12) < 0.5).mean() > 0.95
    assert np.all(disparity[:, :31] == 0), "the left strip the right camera cannot see stays invalid"
    assert confidence.min() >= 0 and confidence.max() <= 1
    with pytest.raises(ValueError, match="uint8"):
        sgmgrasp.Matcher().compute(left.astype(np.float32), right)
    with pytest.raises(ValueError, match="shape"):
        sgmgrasp.Matcher().compute(left, right[:, :50])
    with sgmgrasp.Matcher({"matcher": "opencv_sgbm", "sgbm": {"num_disparities": 32}}) as m:
        d = m.compute(left, right)
    assert (np.abs(d[5:-5, 40:-5] - 12) < 1.0).mean() > 0.9


def _write_box(folder, name, half):
    v = [(x, y, z) for z in (-half[2], half[2]) for y in (-half[1], half[1]) for x in (-half[0], half[0])]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    lines = [f"v {x} {y} {z}" for x, y, z in v] + [f"f {a} {b} {c} {d}" for a, b, c, d in faces]
    folder.mkdir(exist_ok=True)
    (folder / name).write_text("\n".join(lines) + "\n")


def test_mixed_source_draws_families_random_objects_and_meshes_of_several_folders(tmp_path):
    _write_box(tmp_path / "a", "box.obj", (0.02, 0.015, 0.01))
    _write_box(tmp_path / "b", "slab.obj", (0.03, 0.02, 0.005))
    config = {**SMALL_CONFIG, "min_objects": 3, "max_objects": 3, "object_source": "mixed",
              "families": [9, 23], "source_weight_families": 1.0, "source_weight_random": 1.0,
              "source_weight_meshes": 1.0, "mesh_dir": f"{tmp_path / 'a'}:{tmp_path / 'b'}",
              "matcher": "none", "annotate": 0}
    seen = set()
    with sgmgrasp.Generator(config) as g:
        assert g.mesh_count == 2   # the files of both folders, in that order
        for seed in range(12):
            for obj in g.generate(seed).objects:
                if obj["source"] == "mesh_dir":
                    assert obj["family_id"] in (0, 1)
                    seen.add(("mesh", obj["family_id"], obj["triangle_count"]))
                else:
                    assert obj["family_id"] in (9, 23, sgmgrasp.RANDOM_FAMILY)
                    seen.add(("random" if obj["family_id"] == sgmgrasp.RANDOM_FAMILY else "family",))
        a, b = g.generate(5), g.generate(5)
        np.testing.assert_array_equal(a.depth_gt, b.depth_gt)
    assert {("family",), ("random",), ("mesh", 0, 12), ("mesh", 1, 12)} <= seen


def test_mixed_source_needs_a_positive_weight_and_a_folder_for_meshes():
    with pytest.raises(ValueError, match="source_weight_families, source_weight_random and source_weight_meshes"):
        sgmgrasp.validate_config({"object_source": "mixed", "source_weight_families": 0.0})
    with pytest.raises(ValueError, match="mesh_dir must name a directory when object_source is SGG_OBJECTS_MIXED"):
        sgmgrasp.validate_config({"object_source": "mixed", "source_weight_meshes": 1.0})
    with pytest.raises(ValueError, match="source_weight_random"):
        sgmgrasp.validate_config({"source_weight_random": -1.0})
    # Random objects alone, through the family mask.
    with sgmgrasp.Generator({**SMALL_CONFIG, "families": [sgmgrasp.RANDOM_FAMILY]}) as g:
        assert g.generate(1).objects[0]["family_id"] == sgmgrasp.RANDOM_FAMILY
