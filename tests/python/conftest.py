"""Test set-up: the packages under test, and torch kept to one intra-op thread (the DataLoader
workers and native threads share 2 cores).

sgmgrasp and torch_data come from this tree through the editable install `make deps` makes
(`pip install -e .`), no PYTHONPATH: the same for this process, DataLoader workers started with
spawn, and torchrun ranks. A run against another copy of them stops here.
"""
import importlib.util
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

for _name, _folder in (("sgmgrasp", os.path.join(ROOT, "pybind", "sgmgrasp")),
                       ("torch_data", os.path.join(ROOT, "torch_data"))):
    _spec = importlib.util.find_spec(_name)
    _origin = os.path.realpath(_spec.origin) if _spec and _spec.origin else None
    if _origin is None or os.path.dirname(_origin) != os.path.realpath(_folder):
        pytest.exit(f"{_name} does not import from {_folder} (found: {_origin}); install this "
                    f"clone into the venv with `make deps` (pip install -e .)", returncode=4)

import torch  # noqa: E402

torch.set_num_threads(1)

def load_benchmark(name):
    """benchmarks/<name>.py as a module (the benchmark scripts are not a package)."""
    spec = importlib.util.spec_from_file_location(name, os.path.join(ROOT, "benchmarks", f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


SMALL_CONFIG = {
    "width": 320, "height": 240, "focal_px": 271.5, "cx": 159.5, "cy": 119.5, "sgm": {"num_disparities": 64},
}
