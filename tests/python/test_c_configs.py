"""The C tests' and benchmarks' camera modes (tests/c/test_configs.h) are the Python side's:
the cpu recipe's Medium mode and matcher (torch_data/recipes.py) and the tests' 160 x 120
camera (conftest.TINY_CONFIG). The header cannot import them, so this keeps the two equal."""

import os
import re

from conftest import TINY_CONFIG
from torch_data.recipes import MEDIUM_MODE

HEADER = os.path.join(os.path.dirname(__file__), "..", "c", "test_configs.h")


def header():
    with open(HEADER) as f:
        return f.read()


def defines(text):
    return {name: float(value) for name, value in re.findall(r"#define (SGG_TEST_\w+) ([\d.]+)", text)}


def test_the_medium_mode_and_its_matcher_are_the_cpu_recipes():
    values = defines(header())
    assert {key: values[f"SGG_TEST_MEDIUM_{key.upper()}"] for key in ("width", "height", "focal_px", "cx", "cy")} \
        == {key: MEDIUM_MODE[key] for key in ("width", "height", "focal_px", "cx", "cy")}
    assert values["SGG_TEST_MEDIUM_NUM_DISPARITIES"] == MEDIUM_MODE["sgm"]["num_disparities"]
    assert values["SGG_TEST_MEDIUM_SGM_PATHS"] == MEDIUM_MODE["sgm"]["paths"]


def test_the_tiny_camera_is_conftests():
    body = re.search(r"sgg_test_set_tiny_camera\(sgg_config\* config\) \{(.*?)\}", header(), re.S).group(1)
    assigned = {name: float(value) for name, value in re.findall(r"config->(\w+) = ([\d.]+);", body)}
    assert assigned == {key: float(value) for key, value in TINY_CONFIG.items()}
