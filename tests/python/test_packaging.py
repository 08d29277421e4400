"""`pip install .` as a user does it: the wheel, a fresh venv outside the tree, the console commands,
and `pip install -e .` seeing edits.

The builds run in a copy of the source files an sdist carries (MANIFEST.in), so the tests write
nothing into this tree. The copy's build/ hard-links this tree's built libsgmgrasp (`make lib`
has run before `make test-python`); nothing is compiled again, and that is checked first.

The fresh venvs reuse this interpreter's installed packages (torch, numpy, ... as they are)
through a .pth naming a view of its site-packages without this project in it, and pip installs
with --no-index: a requirement that torch or anything else be replaced or downloaded fails.
"""
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile

import numpy as np
import pytest

from conftest import TINY_CONFIG

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# What an sdist carries (MANIFEST.in): enough to build the wheel.
SOURCES = ["Makefile", "pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "requirements.txt",
           "libsgmgrasp", "pybind/build_sgmgrasp.py", "pybind/sgmgrasp", "torch_data"]
BUILD_OUTPUTS = ("_sgmgrasp_cffi", "libsgmgrasp.so", ".built", "__pycache__")

DATASET = f"RcStreamDataset(11, length=4, crop=96, config={TINY_CONFIG!r})"
# Run by a fresh venv's python from a folder outside the clone: argv = workers, output .npz.
OUTSIDE_SCRIPT = f"""\
import json, os, sys
import numpy as np
import torch
from torch.utils.data import DataLoader
from torch_data import RcStreamDataset
import sgmgrasp, torch_data

torch.set_num_threads(1)
workers, out = int(sys.argv[1]), sys.argv[2]
batch = next(iter(DataLoader({DATASET}, batch_size=2, num_workers=workers)))
np.savez(out, **{{k: v.numpy() for k, v in batch.items()}})
native = sorted({{line.split()[-1] for line in open('/proc/self/maps') if 'sgmgrasp' in line}})
print(json.dumps({{'sgmgrasp': sgmgrasp.__file__, 'torch_data': torch_data.__file__,
                  'torch': torch.__file__, 'native': native, 'cwd': os.getcwd(),
                  'shapes': {{k: list(v.shape) for k, v in batch.items()}}}}))
"""
COMMANDS = {   # console command: its `python -m` form
    "sgmgrasp-train": ["-m", "torch_data.train"],
    "sgmgrasp-export": ["-m", "torch_data.export"],
    "sgmgrasp-preview": ["-m", "sgmgrasp.preview"],
    "sgmgrasp-iou-benchmark": ["-m", "torch_data.iou_benchmark"],
    "sgmgrasp-evaluate": ["-m", "torch_data.evaluate"],
}


def run(command, timeout=600, **kwargs):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update(kwargs.pop("env", {}))
    result = subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env,
                            **kwargs)
    assert result.returncode == 0, f"{command}\n{result.stdout}\n{result.stderr}"
    return result


def _copy_tree(src, dst):
    def ignore(folder, names):
        return [n for n in names if n.startswith(BUILD_OUTPUTS) or n.endswith(".pyc")]
    if os.path.isdir(src):
        shutil.copytree(src, dst, ignore=ignore)          # copy2: mtimes kept, so make agrees
    else:
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        shutil.copy2(src, dst)


def _link(src, dst):
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def copy_sources(copy):
    """A copy of the sources, with this tree's libsgmgrasp build linked into its build/."""
    for name in SOURCES:
        _copy_tree(os.path.join(ROOT, name), str(copy / name))
    build, tree_build = copy / "build", os.path.join(ROOT, "build")
    (build / "obj").mkdir(parents=True)
    (build / "uninstalled").mkdir()
    for name in os.listdir(tree_build):
        path = os.path.join(tree_build, name)
        if os.path.islink(path):
            os.symlink(os.readlink(path), build / name)
        elif name.startswith("libsgmgrasp") and os.path.isfile(path):
            _link(path, build / name)
    tree_obj = os.path.join(tree_build, "obj")
    for folder, _, names in os.walk(tree_obj):       # the ABI glue, and one folder per stage
        (build / "obj" / os.path.relpath(folder, tree_obj)).mkdir(parents=True, exist_ok=True)
        for name in names:
            _link(os.path.join(folder, name), build / "obj" / os.path.relpath(folder, tree_obj) / name)
    shutil.copy2(os.path.join(tree_build, "uninstalled", "sgmgrasp.pc"), build / "uninstalled")
    # Nothing may be compiled or linked again (the hard links would be rewritten in place).
    plan = run(["make", "-n", "-C", str(copy), "--no-print-directory", "lib"]).stdout
    stale = [line for line in plan.splitlines() if "CXX " in line or "LD " in line or "ar rcs" in line]
    assert not stale, "build/ is not up to date with the sources: run `make lib` first\n" + plan
    return copy


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    return copy_sources(tmp_path_factory.mktemp("clone") / "sgmgrasp")


@pytest.fixture(scope="module")
def site_view(tmp_path_factory):
    """This interpreter's site-packages, less this project (its editable install)."""
    view = tmp_path_factory.mktemp("site-view")
    site = sysconfig.get_paths()["purelib"]
    for name in os.listdir(site):
        if not name.lower().startswith(("sgmgrasp", "__editable__", "torch_data")):
            os.symlink(os.path.join(site, name), view / name)
    return view


def fresh_venv(path, site_view):
    run([sys.executable, "-m", "venv", "--without-pip", str(path)])
    python = str(path / "bin" / "python")
    purelib = run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip()
    with open(os.path.join(purelib, "_reuse_installed.pth"), "w") as handle:
        handle.write(f"{site_view}\n")
    return python, purelib


@pytest.fixture(scope="module")
def wheel(source, tmp_path_factory):
    dist = tmp_path_factory.mktemp("dist")
    run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
         "-w", str(dist), str(source)], cwd=str(source), env={"SGMGRASP_MAKE_JOBS": "2"})
    wheels = list(dist.glob("*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


@pytest.fixture(scope="module")
def installed(wheel, site_view, tmp_path_factory):
    """A fresh venv outside the tree with the wheel installed: (python, site-packages)."""
    python, purelib = fresh_venv(tmp_path_factory.mktemp("user") / "venv", site_view)
    result = run([python, "-m", "pip", "install", "--no-index", "--disable-pip-version-check", str(wheel)])
    assert "Successfully installed sgmgrasp-" in result.stdout, result.stdout
    # Only the project went in: torch & co. stayed where they were.
    name, version = wheel.name.split("-")[:2]
    assert sorted(os.listdir(purelib)) == sorted(["_reuse_installed.pth", "sgmgrasp", "torch_data",
                                                  f"{name}-{version}.dist-info"])
    return python, purelib


def test_wheel_carries_the_library_beside_the_extension(wheel, tmp_path):
    assert wheel.name.endswith("-cp310-abi3-linux_x86_64.whl"), wheel.name
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
        archive.extractall(tmp_path)
    assert {"sgmgrasp/libsgmgrasp.so.0", "sgmgrasp/_sgmgrasp_cffi.abi3.so", "sgmgrasp/__init__.py",
            "torch_data/__init__.py", "torch_data/cli.py",
            "torch_data/iou_benchmark.py"} <= names, sorted(names)
    assert not any(n.startswith(("benchmarks/", "tests/", "libsgmgrasp/")) for n in names)
    entry_points = next(n for n in names if n.endswith("entry_points.txt"))
    text = (tmp_path / entry_points).read_text()
    for command in COMMANDS:
        assert f"{command} = " in text, text
    readelf = shutil.which("readelf")
    if readelf:
        dynamic = run([readelf, "-d", str(tmp_path / "sgmgrasp/_sgmgrasp_cffi.abi3.so")]).stdout
        assert "[libsgmgrasp.so.0]" in dynamic and "$ORIGIN" in dynamic, dynamic
        sections = run([readelf, "-S", str(tmp_path / "sgmgrasp/libsgmgrasp.so.0")]).stdout
        assert ".debug_info" not in sections, "the wheel's libsgmgrasp keeps its debug info"
    metadata = (tmp_path / next(n for n in names if n.endswith("METADATA"))).read_text()
    requires = [line.split(":", 1)[1].strip() for line in metadata.splitlines()
                if line.startswith("Requires-Dist:") and "extra ==" not in line]
    assert all(">=" in r and "==" not in r for r in requires), requires   # bounds, never pins
    assert any(r.startswith("torch>=") for r in requires), requires


def test_wheel_in_a_fresh_venv_outside_the_tree_streams_the_same_batches(installed, tmp_path):
    python, purelib = installed
    work = tmp_path / "elsewhere"
    work.mkdir()
    (work / "outside.py").write_text(OUTSIDE_SCRIPT)
    result = run([python, "outside.py", "1", "batch.npz"], cwd=str(work), timeout=300)
    report = json.loads(result.stdout.strip().splitlines()[-1])
    real_purelib = os.path.realpath(purelib)
    for module in ("sgmgrasp", "torch_data"):
        assert os.path.realpath(report[module]).startswith(real_purelib), report
    assert report["native"] and all(os.path.realpath(p).startswith(real_purelib) for p in report["native"]), report
    assert any(p.endswith("/sgmgrasp/libsgmgrasp.so.0") for p in report["native"]), report
    assert not os.path.realpath(report["torch"]).startswith(real_purelib)      # the reused torch
    assert report["shapes"]["x"] == [2, 1, 96, 96] and report["shapes"]["grasps"] == [2, 64, 4, 2]
    for key in ("pos", "cos", "sin", "width"):
        assert report["shapes"][key] == [2, 1, 96, 96], report["shapes"]
    # The in-tree result, this process (the editable install), the same loader.
    import torch
    from torch.utils.data import DataLoader
    from torch_data import RcStreamDataset  # noqa: F401  (used by DATASET)
    expected = next(iter(DataLoader(eval(DATASET), batch_size=2, num_workers=1)))
    with np.load(work / "batch.npz") as got:
        assert sorted(got.files) == sorted(expected)
        for key, value in expected.items():
            assert np.array_equal(got[key], value.numpy()), key
    assert int(expected["num_grasps"].min()) >= 1
    assert torch.count_nonzero(expected["pos"]) > 0


def test_torch_data_name_is_ours_alone_in_the_installed_venv(installed, tmp_path):
    """The naming decision (docs/packaging.md): `torch_data` stays a top-level package; in an
    environment with it installed, no other distribution provides that name."""
    python, _ = installed
    probe = ("import importlib.metadata as m, json; d = m.packages_distributions(); "
             "print(json.dumps({k: d.get(k) for k in ('torch_data', 'sgmgrasp')}))")
    names = json.loads(run([python, "-c", probe], cwd=str(tmp_path)).stdout)
    assert names == {"torch_data": ["sgmgrasp"], "sgmgrasp": ["sgmgrasp"]}, names


def _help_body(text):
    """--help without its usage paragraph (it names the program, and argparse wraps it by length)."""
    return text.split("\n\n", 1)[1]


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_console_command_is_its_python_m_form(installed, command, tmp_path):
    python, _ = installed
    script = os.path.join(os.path.dirname(python), command)
    mine = run([script, "--help"], cwd=str(tmp_path), timeout=300).stdout
    theirs = run([python, *COMMANDS[command], "--help"], cwd=str(tmp_path), timeout=300).stdout
    assert mine.startswith("usage: ") and len(mine) > 200, mine
    assert _help_body(mine) == _help_body(theirs)


def test_export_command_writes_what_the_module_writes(installed, tmp_path):
    """One command run for real: the wheel's sgmgrasp-export and the tree's python -m
    torch_data.export write byte-identical datasets."""
    python, _ = installed
    options = ["--count", "2", "--seed", "3", "--no-progress", "--config",
               json.dumps(TINY_CONFIG)]
    run([os.path.join(os.path.dirname(python), "sgmgrasp-export"), "--out", "wheel", *options],
        cwd=str(tmp_path), timeout=300)
    run([sys.executable, "-m", "torch_data.export", "--out", "tree", *options], cwd=str(tmp_path),
        timeout=300)
    files = sorted(os.path.relpath(os.path.join(d, f), tmp_path / "tree")
                   for d, _, fs in os.walk(tmp_path / "tree") for f in fs)
    assert len(files) >= 4, files
    for name in files:
        assert (tmp_path / "wheel" / name).read_bytes() == (tmp_path / "tree" / name).read_bytes(), name


def test_editable_install_sees_edits_without_reinstalling(site_view, tmp_path):
    source = copy_sources(tmp_path / "clone")
    python, _ = fresh_venv(tmp_path / "venv", site_view)
    run([python, "-m", "pip", "install", "-q", "--no-index", "--no-build-isolation",
         "--disable-pip-version-check", "-e", str(source)], env={"SGMGRASP_MAKE_JOBS": "2"})
    probe = ("import sgmgrasp, torch_data; print(sgmgrasp.__file__); print(torch_data.__file__); "
             "print(sgmgrasp.version()); print(getattr(torch_data, 'EDIT_PROBE', None))")
    before = run([python, "-c", probe], cwd=str(tmp_path)).stdout.split()
    assert before[:2] == [str(source / "pybind/sgmgrasp/__init__.py"), str(source / "torch_data/__init__.py")]
    assert before[3] == "None"
    with open(source / "torch_data" / "__init__.py", "a") as handle:
        handle.write("\nEDIT_PROBE = 'edited'\n")
    (source / "torch_data" / "probe_module.py").write_text("VALUE = 42\n")
    after = run([python, "-c", probe + "; from torch_data.probe_module import VALUE; print(VALUE)"],
                cwd=str(tmp_path)).stdout.split()
    assert after[3:] == ["edited", "42"], after
