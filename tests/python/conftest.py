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


from torch_data.recipes import MEDIUM_INTRINSICS  # noqa: E402

# The test configurations: rc_visard's Medium-mode image (the library's default SGM paths, 64
# disparities), and a 160 x 120 image for tests that generate many samples.
SMALL_CONFIG = {**MEDIUM_INTRINSICS, "sgm": {"num_disparities": 64}}
TINY_CONFIG = {"width": 160, "height": 120, "focal_px": 136.0, "cx": 79.5, "cy": 59.5}


class OracleModel(torch.nn.Module):
    """GG-CNN's interface answering each input with the stored target maps of the item it is
    the input of, and with zero maps (on which GG-CNN's rule detects nothing) for any other:
    ``OracleModel(items)`` scores what the items' own labels score, ``OracleModel([])`` 0."""

    def __init__(self, items):
        super().__init__()
        from torch_data.targets import TARGET_MAPS
        self.maps = {item['x'].numpy().tobytes(): [item[key] for key in TARGET_MAPS]
                     for item in items}
        if len(self.maps) != len(items):
            raise ValueError("two items have the same input: an oracle cannot tell them apart")

    def forward(self, x):
        found = [self.maps.get(xi.cpu().contiguous().numpy().tobytes()) for xi in x]
        return tuple(torch.stack([maps[k] if maps is not None else torch.zeros_like(xi.cpu())
                                  for maps, xi in zip(found, x)]).to(x.device)
                     for k in range(4))
