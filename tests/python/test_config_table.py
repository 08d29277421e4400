"""The parameter table (libsgmgrasp/src/config.cpp, sgg_config_field_*) is the one source of
every field's range: each field validates at both bounds and is refused just outside them,
naming itself, and the range comment of every field in sgmgrasp.h says the same."""
import math
import os
import re

import numpy as np
import pytest

import sgmgrasp
from sgmgrasp._core import ffi

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HEADER = os.path.join(ROOT, "libsgmgrasp", "include", "sgmgrasp.h")
FIELDS = sgmgrasp.config_fields()
STRUCTS = {"": "sgg_config", "sgm.": "sgg_sgm_params", "sgbm.": "sgg_sgbm_params",
           "annotation.": "sgg_annotate_params", "colour.": "sgg_colour_params"}


def c_type(name):
    group, _, field = name.rpartition(".")
    ctype = ffi.typeof(STRUCTS[group + "." if group else ""])
    return dict(ctype.fields)[field].type.cname      # 'int32_t', 'float' or 'double'


def stage_config(name, value):
    """A config with `name` = value, its stage switched on and the fields that depend on it
    moved out of its way (cx inside the image, max >= min, p2 > p1, ...)."""
    cfg = {}
    if name.startswith("sgbm."):
        cfg.update(matcher="opencv_sgbm", width=1024, cx=511.5)   # width > min + num disparities
    if name in ("width", "height"):
        cfg["cx" if name == "width" else "cy"] = max(0.0, (value - 1) / 2)
    if name in ("cx", "cy"):
        cfg["width" if name == "cx" else "height"] = 4096
    pairs = {"min_objects": "max_objects", "support_albedo_min": "support_albedo_max",
             "drop_height_min": "drop_height_max", "camera_distance_min": "camera_distance_max",
             "sgm.p1": "sgm.p2", "sgbm.p1": "sgbm.p2"}
    for low, high in pairs.items():
        if name == low:
            cfg[high] = as_field(high, min(FIELDS[high][1], max(value + (low == "sgbm.p1"), FIELDS[high][0])))
        if name == high:
            cfg[low] = as_field(low, max(FIELDS[low][0], min(value - (low == "sgbm.p1"), FIELDS[low][1])))
    if name == "annotation.gripper_max_opening":
        cfg["annotation.min_opening"] = 0.0
    if name == "object_source":
        cfg["mesh_dir"] = "/nonexistent"      # validation does not look at the directory
    if name.startswith("colour.") and name != "colour.enabled":
        cfg["colour.enabled"] = 1             # its fields are checked with the camera on
        # An image of its own (width and height both 0 or both >= 16), the principal point inside.
        own = {"colour.width": 4096, "colour.height": 4096, "colour.cx": 4096, "colour.cy": 4096}
        if name in ("colour.width", "colour.height"):
            other = "colour.height" if name == "colour.width" else "colour.width"
            cfg[other] = 0 if value == 0 else min(4096, max(16, value))
        else:
            cfg.update({"colour.width": 2048, "colour.height": 2048, "colour.cx": 1000.0, "colour.cy": 1000.0})
            if name in ("colour.cx", "colour.cy"):
                cfg["colour.width" if name == "colour.cx" else "colour.height"] = own[name]
    cfg[name] = value
    return cfg


def outside(name, bound, direction):
    kind = c_type(name)
    if kind == "int32_t":
        return int(bound) + direction
    if kind == "float":
        return float(np.nextafter(np.float32(bound), np.float32(direction * np.inf)))
    return math.nextafter(bound, direction * math.inf)


def as_field(name, value):
    return int(value) if c_type(name) == "int32_t" else float(value)


@pytest.mark.parametrize("name", sorted(FIELDS))
def test_every_field_valid_at_its_bounds_and_refused_just_outside(name):
    lo, hi, default = FIELDS[name]
    assert lo <= default <= hi
    for bound in (lo, hi):
        sgmgrasp.validate_config(stage_config(name, as_field(name, bound)))
    for bound, direction in ((lo, -1), (hi, +1)):
        value = outside(name, bound, direction)
        with pytest.raises(ValueError, match=re.escape(name)):
            sgmgrasp.validate_config(stage_config(name, value))
    for bad in (float("nan"), float("inf"), -float("inf")):
        if c_type(name) != "int32_t":
            with pytest.raises(ValueError, match=re.escape(name)):
                sgmgrasp.validate_config(stage_config(name, bad))


def test_table_covers_every_numeric_field_of_the_structs():
    # Every int32_t/float/double field of the four structs is in the table, except those
    # whose rule is not an interval (bit mask, seed, struct_size, min_opening < max).
    not_intervals = {"family_mask", "projector_pattern_seed", "struct_size", "annotation.min_opening"}
    for prefix, struct in STRUCTS.items():
        for field, info in ffi.typeof(struct).fields:
            if info.type.kind != "primitive" or info.type.cname not in ("int32_t", "float", "double"):
                continue
            assert prefix + field in FIELDS or prefix + field in not_intervals, prefix + field


def header_comments():
    """{field name: its comment} for the fields of the four structs in sgmgrasp.h."""
    text = open(HEADER, encoding="utf-8").read()
    macros = dict(re.findall(r"#define (SGG_MAX_\w+) (\d+)", text))
    out = {}
    for prefix, struct in STRUCTS.items():
        body = re.search(r"typedef struct %s \{(.*?)\} %s;" % (struct, struct), text, re.S).group(1)
        # One declaration, then its comment (which may span lines).
        for decl, comment in re.findall(r"^\s*(?:const )?\w+\*?\s+([\w, ]+);\s*/\*(.*?)\*/", body, re.S | re.M):
            for field in decl.split(","):
                out[prefix + field.strip()] = " ".join(comment.split())
    return out, macros


def documented_range(comment, macros, enums):
    def number(token):
        token = token.strip()
        if token in macros:
            return float(macros[token])
        m = re.fullmatch(r"(SGG_MAX_\w+) - (\d+)", token)
        if m:
            return float(macros[m.group(1)]) - float(m.group(2))
        try:
            return float(token)
        except ValueError:
            return None    # symbolic ("p1"): another field's value
    m = re.search(r"\[([^\[\],]+),\s*([^\[\]]+?)\]", comment)
    if m:
        return number(m.group(1)), number(m.group(2))
    if re.match(r"0/1\b", comment) or re.match(r"0: .*; 1: ", comment):
        return 0.0, 1.0
    m = re.match(r"enum (sgg_\w+)", comment)
    if m:
        values = enums[m.group(1)]
        return float(min(values)), float(max(values))
    m = re.match(r"(\d+) <= min <= max <= (SGG_MAX_\w+)", comment)
    if m:
        return float(m.group(1)), float(macros[m.group(2)])
    return None


def test_header_range_comments_match_the_table():
    comments, macros = header_comments()
    text = open(HEADER, encoding="utf-8").read()
    enums = {}
    for name, body in re.findall(r"enum (sgg_\w+) \{(.*?)\};", text, re.S):
        enums[name] = [int(v) for v in re.findall(r"= (-?\d+)", body)]
    # Fields whose comment states the rule in words; the table holds its static bounds.
    in_words = {"cx": "inside the image", "cy": "inside the image",
                "sgm.paths": "3 (SGBM_3WAY's set), 4, 5 (SGBM's set), 8 or 16",
                "colour.width": "or both 0", "colour.height": "or both 0",
                "colour.cx": "inside the image", "colour.cy": "inside the image"}
    mismatches = []
    for name, (lo, hi, _) in FIELDS.items():
        assert name in comments, f"{name}: no comment in sgmgrasp.h"
        if name in in_words:
            assert in_words[name] in comments[name], (name, comments[name])
            continue
        documented = documented_range(comments[name], macros, enums)
        assert documented is not None, f"{name}: no range in its comment: {comments[name]!r}"
        dlo, dhi = documented
        tight = np.float32 if c_type(name) == "float" else float
        if dlo is not None and tight(dlo) != tight(lo):
            mismatches.append(f"{name}: header min {dlo}, table {lo}")
        if dhi is not None and tight(dhi) != tight(hi):
            mismatches.append(f"{name}: header max {dhi}, table {hi}")
    assert not mismatches, "\n".join(mismatches)


def test_unknown_field_is_refused_by_name():
    from sgmgrasp._core import lib
    lo = ffi.new("double*")
    assert lib.sgg_config_field_bounds(b"no_such_field", lo, ffi.NULL, ffi.NULL) == lib.SGG_EINVAL
    assert "no_such_field" in ffi.string(lib.sgg_last_error()).decode()


def test_messages_print_small_values_exactly():
    with pytest.raises(ValueError, match=r"mesh_scale = 1e-07 is out of range \[1e-06, 1000\]"):
        sgmgrasp.validate_config({"mesh_scale": 1e-7})
