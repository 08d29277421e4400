"""Hardening through the binding: narrow images for OpenCV SGBM, concurrent use of one handle,
error classes of corrupt meshes, warnings of suspicious meshes (ODE's messages: test_hardening.cpp)."""
import os
import subprocess
import sys
import threading
import warnings

import numpy as np
import pytest
from conftest import MEDIUM_INTRINSICS, SMALL_CONFIG

import sgmgrasp


def run_python(code, timeout=300):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout)


def test_opencv_sgbm_matcher_on_every_narrow_width_raises_not_crashes():
    # In a subprocess: the width 127 used to be a segfault, which would take pytest down with it.
    code = """
import numpy as np, sgmgrasp
m = sgmgrasp.Matcher({"matcher": "opencv_sgbm"})
bound = 0 + 128     # default sgbm.min_disparity + sgbm.num_disparities
rng = np.random.default_rng(0)
for w in range(1, 200):
    img = rng.integers(0, 255, (24, w), dtype=np.uint8)
    try:
        d = m.compute(img, img)
        assert w > bound, w
        assert d.shape == (24, w)
    except ValueError as e:
        assert w <= bound, (w, e)
        assert "width" in str(e), e
print("ok")
"""
    r = run_python(code)
    assert r.returncode == 0 and "ok" in r.stdout, (r.returncode, r.stdout, r.stderr[-2000:])


def test_opencv_sgbm_config_narrower_than_its_range_is_refused():
    with pytest.raises(ValueError, match="width"):
        sgmgrasp.Generator({"matcher": "opencv_sgbm", "sgbm": {"min_disparity": 512, "num_disparities": 256}})
    with pytest.raises(ValueError, match="width"):
        sgmgrasp.Generator({"matcher": "opencv_sgbm", "width": 71, "height": 231, "cx": 35, "cy": 115})


def test_a_generator_held_by_one_thread_refuses_a_second():
    gen = sgmgrasp.Generator(dict(SMALL_CONFIG, annotate=0))
    entered, release = threading.Event(), threading.Event()

    def hold():  # what a thread inside sgg_ctx_generate looks like to the others
        with gen._using():
            entered.set()
            release.wait(30)

    t = threading.Thread(target=hold)
    t.start()
    assert entered.wait(30)
    try:
        with pytest.raises(sgmgrasp.ConcurrentUseError, match="another thread"):
            gen.generate(1)
        with pytest.raises(sgmgrasp.ConcurrentUseError):
            gen.close()
    finally:
        release.set()
        t.join()
    assert gen.generate(1).seed == 1   # free again
    gen.close()


def test_two_threads_on_one_generator_never_get_wrong_samples():
    # It used to segfault 1 time in 5 and return wrong samples the other 4: now every sample
    # either equals the one generated alone or the call raised ConcurrentUseError.
    config = dict(SMALL_CONFIG, annotate=0, matcher="none")
    with sgmgrasp.Generator(config) as ref:
        expected = {seed: ref.generate(seed).left.tobytes() for seed in range(6)}
    gen = sgmgrasp.Generator(config)
    results, refused = [], []

    def work(offset):
        for k in range(6):
            seed = (k + offset) % 6
            try:
                results.append((seed, gen.generate(seed).left.tobytes()))
            except sgmgrasp.ConcurrentUseError:
                refused.append(seed)

    threads = [threading.Thread(target=work, args=(i * 3,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    gen.close()
    assert len(results) + len(refused) == 12
    assert results, "every call was refused: nothing was compared"
    for seed, left in results:
        assert left == expected[seed], seed


def write_box(path, half):
    hx, hy, hz = half
    lines = [f"v {x} {y} {z}" for z in (-hz, hz) for y in (-hy, hy) for x in (-hx, hx)]
    faces = ["1 3 4", "1 4 2", "5 6 8", "5 8 7", "1 2 6", "1 6 5", "3 7 8", "3 8 4", "1 5 7", "1 7 3",
             "2 4 8", "2 8 6"]
    path.write_text("\n".join(lines + ["f " + f for f in faces]) + "\n")


@pytest.mark.parametrize("name, content", [
    ("empty.obj", b""),
    ("nan.obj", b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
    ("badindex.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                     b"property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                     b"0 0 0\n1 0 0\n0 1 0\n3 0 1 77777\n"),
    ("random.stl", bytes(np.random.default_rng(3).integers(0, 256, 3000, dtype=np.uint8))),
    ("lying.off", b"OFF\n1000000000 1000000000 0\n"),
])
def test_corrupt_mesh_is_emesh_naming_the_file(tmp_path, name, content):
    (tmp_path / name).write_bytes(content)
    with pytest.raises(sgmgrasp.SgmGraspError) as info:
        sgmgrasp.Generator(dict(SMALL_CONFIG, object_source="mesh_dir", mesh_dir=str(tmp_path)))
    assert info.value.code == -4, info.value           # SGG_EMESH, not SGG_EIO
    assert isinstance(info.value, OSError)
    assert name in info.value.message


def test_mesh_in_metres_gives_a_warning(tmp_path):
    write_box(tmp_path / "big.obj", (20, 10, 5))        # 40 m across: written in mm, read as m
    with pytest.warns(sgmgrasp.SgmGraspWarning, match="mesh_scale"):
        gen = sgmgrasp.Generator(dict(SMALL_CONFIG, object_source="mesh_dir", mesh_dir=str(tmp_path)))
    assert any("big.obj" in w for w in gen.warnings)
    gen.close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with sgmgrasp.Generator(dict(SMALL_CONFIG, object_source="mesh_dir", mesh_dir=str(tmp_path),
                                     mesh_scale=0.001)) as ok:
            assert ok.warnings == []


def test_absurd_mesh_size_is_refused_at_load(tmp_path):
    write_box(tmp_path / "huge.obj", (1e25, 1e25, 1e25))   # ODE used to abort the process on it
    with pytest.raises(sgmgrasp.SgmGraspError, match="huge.obj") as info:
        sgmgrasp.Generator(dict(SMALL_CONFIG, object_source="mesh_dir", mesh_dir=str(tmp_path)))
    assert info.value.code == -4


def test_opencv_sgbm_with_more_threads_than_cores_keeps_stderr_clean():
    # threads = 163 (the fuzz target found it) made OpenCV's TBB back end print "TBB Warning:
    # The number of workers is currently limited to ..." on the host's stderr. In a subprocess,
    # so that the process's own stderr is what is checked.
    result = run_python(f"""
import os, sgmgrasp
config = dict({MEDIUM_INTRINSICS!r}, max_objects=1, matcher="opencv_sgbm")
with sgmgrasp.Generator(dict(config, threads=2)) as gen:
    first = gen.generate(1).depth.copy()
with sgmgrasp.Generator(dict(config, threads=min(163, os.cpu_count() + 100))) as gen:
    again = gen.generate(1).depth.copy()
assert (first == again).all(), "the depth depends on the thread count"
print("done")
""")
    assert result.returncode == 0, result.stderr
    assert "done" in result.stdout
    assert result.stderr == "", result.stderr
