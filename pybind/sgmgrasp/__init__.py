"""sgmgrasp: seeded synthetic stereo depth (SGM) with antipodal grasp labels.

    import sgmgrasp
    with sgmgrasp.Generator({"sensor": "rc_visard65", "max_objects": 3}) as gen:
        s = gen.generate(42)
        s.depth      # float32 (H, W) SGM depth in metres, 0 = unmatched
        s.grasps     # structured array of grasp rectangles

Arrays are zero-copy, read-only views of memory owned by the native sample;
they keep that sample alive.
"""
from ._core import (
    FAMILY_COUNT,
    MASK_BIN,
    MASK_SUPPORT,
    RANDOM_FAMILY,
    SENSORS,
    SHAPE_FAMILY_COUNT,
    ConcurrentUseError,
    Generator,
    Matcher,
    Sample,
    SgmGraspError,
    SgmGraspWarning,
    config_fields,
    default_config,
    family_categories,
    family_names,
    validate_config,
    version,
)

__all__ = [
    "FAMILY_COUNT",
    "MASK_BIN",
    "MASK_SUPPORT",
    "RANDOM_FAMILY",
    "SENSORS",
    "SHAPE_FAMILY_COUNT",
    "ConcurrentUseError",
    "SgmGraspWarning",
    "config_fields",
    "Generator",
    "Matcher",
    "Sample",
    "SgmGraspError",
    "default_config",
    "family_categories",
    "family_names",
    "validate_config",
    "version",
]
__version__ = version()
