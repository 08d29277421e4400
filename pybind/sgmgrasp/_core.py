"""Thin wrappers over the C handles: construction, error checks, zero-copy views."""
import contextlib
import difflib
import threading
import warnings

import numpy as np

from ._sgmgrasp_cffi import ffi, lib

EXPECTED_MAJOR = 0
if lib.sgg_version_number() // 10000 != EXPECTED_MAJOR:
    raise ImportError(
        f"libsgmgrasp {ffi.string(lib.sgg_version_string()).decode()} does not match "
        f"this binding (major {EXPECTED_MAJOR}); rebuild with `make pybind`"
    )

FAMILY_COUNT = int(lib.sgg_family_count())
# Ids 0 .. SHAPE_FAMILY_COUNT - 1 are the shape families that family splits divide;
# RANDOM_FAMILY is the random objects (unions of random convex pieces), never held out.
SHAPE_FAMILY_COUNT = int(lib.SGG_SHAPE_FAMILY_COUNT)
RANDOM_FAMILY = int(lib.SGG_FAMILY_RANDOM_CONVEX)
# Mask values besides the object instances 1..K (enum sgg_mask_value).
MASK_SUPPORT = int(lib.SGG_MASK_SUPPORT)
MASK_BIN = int(lib.SGG_MASK_BIN)

_ENUMS = {
    "sensor": {"rc_visard65": lib.SGG_SENSOR_RC_VISARD65, "rc_visard160": lib.SGG_SENSOR_RC_VISARD160,
               "realsense_d415": lib.SGG_SENSOR_REALSENSE_D415, "realsense_d435": lib.SGG_SENSOR_REALSENSE_D435},
    "object_source": {"procedural": lib.SGG_OBJECTS_PROCEDURAL, "mesh_dir": lib.SGG_OBJECTS_MESH_DIR,
                      "mixed": lib.SGG_OBJECTS_MIXED},
    "matcher": {"none": lib.SGG_MATCHER_NONE, "sgm": lib.SGG_MATCHER_SGM, "opencv_sgbm": lib.SGG_MATCHER_OPENCV_SGBM},
    "mode": {"sgbm": lib.SGG_SGBM_MODE_SGBM, "hh": lib.SGG_SGBM_MODE_HH,
             "sgbm_3way": lib.SGG_SGBM_MODE_SGBM_3WAY, "hh4": lib.SGG_SGBM_MODE_HH4},
}
# The sensor presets a config's "sensor" names (enum sgg_sensor), in the enum's order.
SENSORS = tuple(_ENUMS["sensor"])
_CATEGORIES = ["thin", "spherical", "cylindrical", "polyhedral", "bulky", "tool", "random"]

GRASP_DTYPE = np.dtype(
    [
        ("center_x", "<f4"), ("center_y", "<f4"), ("angle", "<f4"), ("opening", "<f4"), ("jaw", "<f4"),
        ("antipodality", "<f4"), ("score", "<f4"), ("object", "<i4"),
        ("contact_a", "<f4", (3,)), ("contact_b", "<f4", (3,)),
    ]
)
assert GRASP_DTYPE.itemsize == ffi.sizeof("sgg_grasp")


class SgmGraspError(Exception):
    """A libsgmgrasp failure: .code (negative status), .status (its name) and .message."""

    def __init__(self, code, message):
        self.code = int(code)
        self.status = ffi.string(lib.sgg_status_str(code)).decode()
        self.message = message
        super().__init__(f"{message} ({self.status}, {self.code})")


class _InvalidArgument(SgmGraspError, ValueError):
    pass


class _NoMemory(SgmGraspError, MemoryError):
    pass


class _FileError(SgmGraspError, OSError):
    pass


class SgmGraspWarning(UserWarning):
    """Something libsgmgrasp loaded or did that is probably not what was meant."""


class ConcurrentUseError(SgmGraspError, RuntimeError):
    """A handle was used by a second thread while the first was still inside a call."""

    def __init__(self, what):
        super().__init__(lib.SGG_ESTATE, f"{what} is being used by another thread: a handle must not be "
                                         "used by two threads at once (make one per thread)")


def _lines(c_string):
    text = ffi.string(c_string).decode(errors="replace")
    return [line for line in text.split("\n") if line]


def _error(code, message):
    cls = {lib.SGG_EINVAL: _InvalidArgument, lib.SGG_ENOMEM: _NoMemory, lib.SGG_EIO: _FileError,
           lib.SGG_EMESH: _FileError}.get(code, SgmGraspError)
    return cls(code, message)


def _check(rc, message_fn):
    if rc != lib.SGG_OK:
        raise _error(rc, ffi.string(message_fn()).decode(errors="replace"))


def version():
    return ffi.string(lib.sgg_version_string()).decode()


def family_names():
    return [ffi.string(lib.sgg_family_name(i)).decode() for i in range(FAMILY_COUNT)]


def family_categories():
    return [_CATEGORIES[lib.sgg_family_category(i)] for i in range(FAMILY_COUNT)]


def _struct_to_dict(cdata, ctype):
    out = {}
    ctype = ctype if isinstance(ctype, ffi.CType) else ffi.typeof(ctype)
    for name, field in ctype.fields:
        value = getattr(cdata, name)
        if field.type.kind == "struct":
            out[name] = _struct_to_dict(value, field.type)
        elif field.type.kind == "pointer":
            out[name] = None if value == ffi.NULL else ffi.string(value).decode()
        else:
            out[name] = value
    return out


def config_fields():
    """The library's parameter table: {name: (min, max, default)} of every range-checked field."""
    out = {}
    lo, hi, default = ffi.new("double*"), ffi.new("double*"), ffi.new("double*")
    for i in range(lib.sgg_config_field_count()):
        name = ffi.string(lib.sgg_config_field_name(i)).decode()
        _check(lib.sgg_config_field_bounds(name.encode(), lo, hi, default), lib.sgg_last_error)
        out[name] = (lo[0], hi[0], default[0])
    return out


def validate_config(config):
    """Raises the library's error for a config dict that sgg_ctx_new would refuse (no mesh is
    loaded); else returns the whole config it checked, as default_config() spells it: what a
    sensor preset set, and every field left at its default."""
    cfg, _keepalive = _make_config(config)
    _check(lib.sgg_config_validate(cfg), lib.sgg_last_error)
    resolved = _struct_to_dict(cfg[0], "sgg_config")
    del resolved["struct_size"]
    return resolved


def default_config():
    """The library's defaults as a nested dict (keys are sgg_config fields)."""
    cfg = ffi.new("sgg_config*")
    _check(lib.sgg_config_init_sized(cfg, ffi.sizeof("sgg_config")), lib.sgg_last_error)
    d = _struct_to_dict(cfg[0], "sgg_config")
    del d["struct_size"]
    return d


def _set_field(target, key, value, keepalive):
    fields = dict(ffi.typeof(target).item.fields) if ffi.typeof(target).kind == "pointer" else None
    if key not in fields:
        close = difflib.get_close_matches(key, fields, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise _InvalidArgument(lib.SGG_EINVAL, f"unknown config key '{key}'{hint}")
    ftype = fields[key].type
    if ftype.kind == "struct":
        if not isinstance(value, dict):
            raise _InvalidArgument(lib.SGG_EINVAL, f"config key '{key}' takes a dict")
        sub = ffi.addressof(target[0], key)
        for k, v in value.items():
            _set_field(sub, k, v, keepalive)
        return
    if isinstance(value, str) and key in _ENUMS:
        if value not in _ENUMS[key]:
            raise _InvalidArgument(lib.SGG_EINVAL, f"{key} = '{value}' is not one of {sorted(_ENUMS[key])}")
        value = _ENUMS[key][value]
    if ftype.kind == "pointer":
        buf = ffi.new("char[]", str(value).encode())
        keepalive.append(buf)
        value = buf
    elif isinstance(value, bool):
        value = int(value)
    try:
        setattr(target[0], key, value)
    except (TypeError, OverflowError) as e:
        raise _InvalidArgument(lib.SGG_EINVAL, f"config key '{key}' = {value!r}: {e}") from None


def _make_config(config):
    """sgg_config from a dict: 'sensor' first (a preset), then every other key;
    nested dicts or dotted keys ('sgm.p2') for the sgm/sgbm/annotation groups;
    'families' (list of ids) for family_mask."""
    cfg = ffi.new("sgg_config*")
    keepalive = []
    _check(lib.sgg_config_init_sized(cfg, ffi.sizeof("sgg_config")), lib.sgg_last_error)
    config = dict(config or {})
    sensor = config.pop("sensor", None)
    if sensor is not None:
        if isinstance(sensor, str):
            if sensor not in _ENUMS["sensor"]:
                raise _InvalidArgument(lib.SGG_EINVAL, f"sensor = '{sensor}' is not one of {sorted(_ENUMS['sensor'])}")
            sensor = _ENUMS["sensor"][sensor]
        _check(lib.sgg_config_set_sensor(cfg, sensor), lib.sgg_last_error)
    families = config.pop("families", None)
    if families is not None:
        mask = 0
        for f in families:
            if not 0 <= int(f) < FAMILY_COUNT:
                raise _InvalidArgument(lib.SGG_EINVAL, f"family id {f} is out of range [0, {FAMILY_COUNT - 1}]")
            mask |= 1 << int(f)
        config["family_mask"] = mask
    for key, value in config.items():
        if "." in key:
            group, sub = key.split(".", 1)
            _set_field(cfg, group, {sub: value}, keepalive)
        else:
            _set_field(cfg, key, value, keepalive)
    return cfg, keepalive


class _View:
    """Exposes C-owned memory to numpy while keeping its owner alive."""

    __slots__ = ("_owner", "__array_interface__")

    def __init__(self, owner, ptr, shape, strides, typestr):
        self._owner = owner
        self.__array_interface__ = {
            "shape": shape,
            "strides": strides,
            "typestr": typestr,
            "data": (int(ffi.cast("uintptr_t", ptr)), True),  # read-only
            "version": 3,
        }


def _pose(values):
    return np.array(list(values), dtype=np.float64).reshape(4, 4)


class Sample:
    """One generated sample; its arrays are zero-copy views of native memory."""

    _IMAGES = {
        "left": lib.SGG_IMAGE_LEFT, "right": lib.SGG_IMAGE_RIGHT, "depth_gt": lib.SGG_IMAGE_DEPTH_GT,
        "mask": lib.SGG_IMAGE_MASK, "disparity": lib.SGG_IMAGE_DISPARITY, "depth": lib.SGG_IMAGE_DEPTH,
        "confidence": lib.SGG_IMAGE_CONFIDENCE, "colour": lib.SGG_IMAGE_COLOUR,
        "colour_depth_gt": lib.SGG_IMAGE_COLOUR_DEPTH_GT, "depth_registered": lib.SGG_IMAGE_DEPTH_REGISTERED,
    }

    def __init__(self):
        ptr = lib.sgg_sample_new()
        if ptr == ffi.NULL:
            raise MemoryError("sgg_sample_new failed")
        self._ptr = ffi.gc(ptr, lib.sgg_sample_free)
        self._info = None

    def _check(self, rc):
        _check(rc, lambda: lib.sgg_sample_last_error(self._ptr))

    @property
    def info(self):
        if self._info is None:
            info = ffi.new("sgg_sample_info*")
            self._check(lib.sgg_sample_info_get(self._ptr, info))
            self._info = info
        return self._info[0]

    def image(self, name):
        img = ffi.new("sgg_image*")
        self._check(lib.sgg_sample_image(self._ptr, self._IMAGES[name], img))
        if img.format == lib.SGG_FORMAT_RGB8:  # (H, W, 3), red first
            view = _View(self, img.data, (img.height, img.width, 3), (img.stride_bytes, 3, 1), "|u1")
            return np.asarray(view)
        typestr = "|u1" if img.format == lib.SGG_FORMAT_U8 else "<f4"
        itemsize = 1 if img.format == lib.SGG_FORMAT_U8 else 4
        view = _View(self, img.data, (img.height, img.width), (img.stride_bytes, itemsize), typestr)
        return np.asarray(view)

    left = property(lambda self: self.image("left"))
    right = property(lambda self: self.image("right"))
    depth_gt = property(lambda self: self.image("depth_gt"))
    mask = property(lambda self: self.image("mask"))
    disparity = property(lambda self: self.image("disparity"))
    depth = property(lambda self: self.image("depth"))
    confidence = property(lambda self: self.image("confidence"))
    # The colour camera's (config colour.enabled = 1): uint8 (H, W, 3), its ground-truth depth,
    # and the sensor's depth registered to it.
    colour = property(lambda self: self.image("colour"))
    colour_depth_gt = property(lambda self: self.image("colour_depth_gt"))
    depth_registered = property(lambda self: self.image("depth_registered"))

    def object_pixels(self):
        """Boolean (H, W) array: True where the mask shows an object (neither support nor bin)."""
        mask = self.mask
        return (mask != MASK_SUPPORT) & (mask != MASK_BIN)

    @property
    def seed(self):
        return int(self.info.seed)

    @property
    def intrinsics(self):
        i = self.info
        return {"width": i.width, "height": i.height, "fx": i.fx, "fy": i.fy, "cx": i.cx, "cy": i.cy,
                "baseline": i.baseline_m}

    @property
    def colour_camera(self):
        """The colour camera (config colour.enabled = 1): its intrinsics as ``intrinsics`` gives
        them (no baseline) and ``position``, its centre in the left camera frame (metres)."""
        width, height = ffi.new("int32_t*"), ffi.new("int32_t*")
        k, position = ffi.new("double[4]"), ffi.new("double[3]")
        self._check(lib.sgg_sample_colour_camera(self._ptr, width, height, k, position))
        return {"width": width[0], "height": height[0], "fx": k[0], "fy": k[1], "cx": k[2], "cy": k[3],
                "position": np.array(list(position), dtype=np.float64)}

    @property
    def camera_pose(self):
        """world_from_left_camera, 4x4."""
        return _pose(self.info.camera_pose)

    @property
    def objects(self):
        out = []
        obj = ffi.new("sgg_object_info*")
        for k in range(self.info.object_count):
            self._check(lib.sgg_sample_object(self._ptr, k, obj))
            out.append({
                "instance": obj.instance, "family_id": obj.family_id,
                "source": "mesh_dir" if obj.source == lib.SGG_OBJECTS_MESH_DIR else "procedural",
                "params": list(obj.params),
                "pose_world": _pose(obj.pose_world), "pose_camera": _pose(obj.pose_camera),
                "triangle_count": obj.triangle_count, "dark": bool(obj.material_dark),
                "shiny": bool(obj.material_shiny), "albedo": obj.albedo, "specular": obj.specular,
                "specular_exponent": obj.specular_exponent,
            })
        return out

    @property
    def grasps(self):
        ptr = ffi.new("const sgg_grasp**")
        count = ffi.new("uint32_t*")
        self._check(lib.sgg_sample_grasps(self._ptr, ptr, count))
        n = int(count[0])
        if n == 0:
            return np.zeros(0, dtype=GRASP_DTYPE)
        view = _View(self, ptr[0], (n,), None, GRASP_DTYPE.str)
        view.__array_interface__["descr"] = GRASP_DTYPE.descr
        return np.asarray(view)

    def finger_test(self, center_x, center_y, angle, opening, depth=0.0):
        """The annotator's finger test for a rectangle in the left image (sgg_sample_finger_test):
        (clear, blocker), blocker the mask value of what a finger meets (0 when clear: check
        ``clear``). ``depth`` is the camera depth the fingers descend to, in metres; 0 = the
        ground-truth depth at the centre."""
        grasp = ffi.new("sgg_grasp*")
        grasp.center_x, grasp.center_y = center_x, center_y
        grasp.angle, grasp.opening = angle, opening
        clear, blocker = ffi.new("int32_t*"), ffi.new("int32_t*")
        self._check(lib.sgg_sample_finger_test(self._ptr, grasp, float(depth), clear, blocker))
        return bool(clear[0]), int(blocker[0])

    @property
    def timings(self):
        i = self.info
        return {"scene": i.ms_scene, "physics": i.ms_physics, "render": i.ms_render, "match": i.ms_match,
                "annotate": i.ms_annotate, "total": i.ms_total}

    @property
    def physics_settled(self):
        return bool(self.info.physics_settled)

    @property
    def warnings(self):
        """Messages of this sample's generation (the physics engine's), a list of str."""
        return _lines(lib.sgg_sample_warnings(self._ptr))


class _ConfiguredHandle:
    """A native handle built from a config dict by `new` and released by `free`;
    close() (or the with-statement) frees it deterministically, the GC otherwise."""

    def __init__(self, config, new, free):
        cfg, self._keepalive = _make_config(config)
        status = ffi.new("int*")
        # cffi releases the GIL inside every call, so two Python threads could be inside
        # the same native handle at once (documented as not allowed; it used to crash or
        # return wrong samples): the second one gets ConcurrentUseError instead.
        self._busy = threading.Lock()
        self._ptr = None
        ptr = new(cfg, status)
        if ptr == ffi.NULL:
            raise _error(status[0], ffi.string(lib.sgg_last_error()).decode(errors="replace"))
        self._ptr = ffi.gc(ptr, free)

    @contextlib.contextmanager
    def _using(self):
        """The live handle, held by this thread for the duration of the with-block."""
        if not self._busy.acquire(blocking=False):
            raise ConcurrentUseError(type(self).__name__)
        try:
            if self._ptr is None:
                raise ValueError(f"{type(self).__name__} is closed")
            yield self._ptr
        finally:
            self._busy.release()

    def _live(self):
        if self._ptr is None:
            raise ValueError(f"{type(self).__name__} is closed")
        return self._ptr

    def close(self):
        if not self._busy.acquire(blocking=False):
            raise ConcurrentUseError(type(self).__name__)
        try:
            if self._ptr is not None:
                ffi.release(self._ptr)
                self._ptr = None
        finally:
            self._busy.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _seed(seed):
    seed = int(seed)
    if not 0 <= seed < 2**64:
        raise _InvalidArgument(lib.SGG_EINVAL, f"seed = {seed} is out of range [0, 2**64)")
    return seed


class Generator(_ConfiguredHandle):
    """A native generation context. Not for use by two threads at once."""

    def __init__(self, config=None):
        super().__init__(config, lib.sgg_ctx_new, lib.sgg_ctx_free)
        for line in self.warnings:
            warnings.warn(line, SgmGraspWarning, stacklevel=2)

    def generate(self, seed):
        seed = _seed(seed)
        sample = Sample()
        with self._using() as ptr:
            _check(lib.sgg_ctx_generate(ptr, seed, sample._ptr), lambda: lib.sgg_ctx_last_error(ptr))
        return sample

    def generate_batch(self, seeds):
        """[generate(seed) for seed in seeds], byte for byte, made up to the config's
        'threads' samples at once, one per thread (sgg_ctx_generate_batch): separate samples
        use the cores better than one sample's stages do."""
        seeds = [_seed(seed) for seed in seeds]
        if len(seeds) >= 2**32:
            raise _InvalidArgument(lib.SGG_EINVAL, f"{len(seeds)} seeds: a batch holds fewer than 2**32")
        samples = [Sample() for _ in seeds]
        if not seeds:
            return samples
        seed_array = ffi.new("uint64_t[]", seeds)
        sample_array = ffi.new("sgg_sample*[]", [sample._ptr for sample in samples])
        with self._using() as ptr:
            _check(lib.sgg_ctx_generate_batch(ptr, seed_array, len(seeds), sample_array),
                   lambda: lib.sgg_ctx_last_error(ptr))
        return samples

    @property
    def mesh_count(self):
        with self._using() as ptr:
            return int(lib.sgg_ctx_mesh_count(ptr))

    @property
    def warnings(self):
        """What loading the meshes warned about (sizes in the wrong units, flat meshes)."""
        with self._using() as ptr:
            return _lines(lib.sgg_ctx_warnings(ptr))


class Matcher(_ConfiguredHandle):
    """The stereo matcher on its own, for any rectified uint8 pair (config keys
    'matcher', 'sgm', 'sgbm', 'threads'). Not for use by two threads at once."""

    def __init__(self, config=None):
        super().__init__(config, lib.sgg_matcher_new, lib.sgg_matcher_free)

    def compute(self, left, right, *, confidence=False):
        """Disparity (float32, 0 = invalid) and, for SGM with confidence=True, confidence."""
        left = np.ascontiguousarray(left)
        right = np.ascontiguousarray(right)
        for name, a in (("left", left), ("right", right)):
            if a.dtype != np.uint8 or a.ndim != 2:
                raise _InvalidArgument(lib.SGG_EINVAL, f"{name} must be a 2-D uint8 array, got {a.dtype} {a.shape}")
        if left.shape != right.shape:
            raise _InvalidArgument(lib.SGG_EINVAL, f"left {left.shape} and right {right.shape} differ in shape")
        h, w = left.shape
        disparity = np.empty((h, w), np.float32)
        conf = np.empty((h, w), np.float32) if confidence else None
        with self._using() as ptr:
            rc = lib.sgg_matcher_compute(
                ptr, ffi.from_buffer("uint8_t[]", left), left.strides[0],
                ffi.from_buffer("uint8_t[]", right), right.strides[0], w, h,
                ffi.from_buffer("float[]", disparity, require_writable=True), disparity.strides[0],
                ffi.from_buffer("float[]", conf, require_writable=True) if conf is not None else ffi.NULL,
                conf.strides[0] if conf is not None else 0,
            )
            _check(rc, lambda: lib.sgg_matcher_last_error(ptr))
        return (disparity, conf) if confidence else disparity
