"""Test set-up: import the in-tree binding and torch_data, and keep torch to one
intra-op thread (the DataLoader workers and native threads share 2 cores)."""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
for path in (os.path.join(ROOT, "pybind"), ROOT):
    if path not in sys.path:
        sys.path.insert(0, path)
# Worker processes started with spawn, and torchrun ranks, import from the same places.
os.environ["PYTHONPATH"] = os.pathsep.join(
    [os.path.join(ROOT, "pybind"), ROOT] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])
)

import torch  # noqa: E402

torch.set_num_threads(1)

SMALL_CONFIG = {
    "width": 320, "height": 240, "focal_px": 271.5, "cx": 159.5, "cy": 119.5, "sgm": {"num_disparities": 64},
}
