"""Fuzz target: random configs and corrupt mesh files, each run in a forked child, so that a
crash, an abort, a hang or an unexpected exception is a failure reported with its input.

    .venv/bin/python tests/fuzz/fuzz_sgmgrasp.py               # quick (make test, ~1 min)
    .venv/bin/python tests/fuzz/fuzz_sgmgrasp.py --long        # make test-all
    .venv/bin/python tests/fuzz/fuzz_sgmgrasp.py --replay config:123   # one case again, in-process

Configs: the library's parameter table (sgmgrasp.config_fields) drives the mutations of a
small base config: 1-3 fields set to a random valid value, a bound, one step or ulp outside
it, NaN, +-inf, 0, a huge or negative number. Every config is validated and, when valid,
built into a Generator; the cheap ones also generate a sample, generate it again in a batch
(which must give the same bytes) and finger-test a few random and absurd rectangles on it.
Outcomes allowed: success, or SgmGraspError with a code other than SGG_EINTERNAL.

Meshes: truncated, NaN/inf coordinates, bad indices, empty, degenerate, lying headers
(PLY/OFF/STL counts), random bytes and bit flips, huge coordinates, in OBJ, STL, PLY and
OFF. Each is the only file of a mesh_dir; allowed: success (then one sample is generated,
SGG_EPHYSICS allowed) or SGG_EMESH/SGG_EIO naming the file.
"""
import argparse
import json
import math
import os
import random
import signal
import struct
import sys
import tempfile
import time

import warnings

import sgmgrasp

warnings.simplefilter("ignore", sgmgrasp.SgmGraspWarning)

BASE = {"width": 96, "height": 72, "focal_px": 81.4, "cx": 47.5, "cy": 35.5, "sgm.num_disparities": 32,
        "sgbm.num_disparities": 32, "physics_time_limit_s": 1.0, "annotation.candidates_per_object": 128}
FIELDS = sgmgrasp.config_fields()
SGG_EINTERNAL, SGG_EMESH, SGG_EIO = -99, -4, -3


def _is_int_field(name):
    group, _, field = name.rpartition(".")
    d = sgmgrasp.default_config()
    value = d[group][field] if group else d[field]
    return isinstance(value, int)


INT_FIELDS = {name for name in FIELDS if _is_int_field(name)}


def mutate(rng, name):
    lo, hi, default = FIELDS[name]
    is_int = name in INT_FIELDS
    choice = rng.randrange(11)
    if choice <= 2:                                  # valid, random inside
        v = rng.uniform(lo, hi)
        return int(round(v)) if is_int else v
    if choice == 3:
        return int(lo) if is_int else lo
    if choice == 4:
        return int(hi) if is_int else hi
    if choice == 5:
        return int(lo) - 1 if is_int else math.nextafter(lo, -math.inf)
    if choice == 6:
        return int(hi) + 1 if is_int else math.nextafter(hi, math.inf)
    if choice == 7:
        return rng.choice([0, -1, 2**31 - 1, -2**31]) if is_int else rng.choice([float("nan"), 0.0, -0.0])
    if choice == 8:
        return rng.choice([2**31 - 1, -2**31]) if is_int else rng.choice([float("inf"), -float("inf")])
    if choice == 9:
        return rng.choice([10**6, -10**6]) if is_int else rng.choice([1e300, -1e300, 1e-300, 5e-324])
    return int(default) if is_int else default


def config_case(index, seed):
    rng = random.Random(seed * 1_000_003 + index)
    cfg = dict(BASE)
    for name in rng.sample(sorted(FIELDS), rng.randint(1, 3)):
        cfg[name] = mutate(rng, name)
    if rng.random() < 0.3:
        cfg["matcher"] = rng.choice(["none", "sgm", "opencv_sgbm"])
    return cfg


def cheap(cfg):
    get = lambda k, d: cfg.get(k, d)  # noqa: E731
    try:
        steps = get("physics_time_limit_s", 1.0) / get("physics_step_s", 1 / 400)
        return (get("width", 96) * get("height", 72) <= 200_000 and get("supersampling", 1) <= 2
                and steps <= 4000 and get("max_objects", 1) <= 4
                and get("annotation.candidates_per_object", 128) <= 512
                and get("views_per_scene", 1) >= 1 and get("sgm.paths", 8) in (3, 4, 5, 8, 16))
    except (TypeError, ZeroDivisionError):
        return False


def finger_rectangles(sample, seed):
    """A few rectangles for sgg_sample_finger_test: inside and just outside the image, with
    NaN, infinite, zero, negative and huge angles, openings and depths among them."""
    rng = random.Random(seed)
    k = sample.intrinsics
    odd = [math.nan, math.inf, -1.0, 0.0, 1e30]
    for _ in range(4):
        yield (rng.uniform(-5, k["width"] + 5), rng.uniform(-5, k["height"] + 5),
               rng.choice([rng.uniform(-4, 4), math.nan, math.inf]),
               rng.choice([rng.uniform(0, k["width"])] + odd), rng.choice([0.0, rng.uniform(0, 2)] + odd))


def run_config(cfg, generate):
    try:
        sgmgrasp.validate_config(cfg)
    except sgmgrasp.SgmGraspError as e:
        return "refused", e
    try:
        with sgmgrasp.Generator(cfg) as g:
            if generate and cheap(cfg):
                s = g.generate(1)
                _ = (s.left, s.mask, s.grasps, s.objects)
                # A batch (one sample per thread of the config) must give seed 1 the same bytes.
                batch = g.generate_batch([2, 1])
                if batch[1].left.tobytes() != s.left.tobytes() or batch[1].mask.tobytes() != s.mask.tobytes():
                    raise AssertionError("generate_batch gave seed 1 other bytes than generate")
                for rectangle in finger_rectangles(s, json.dumps(cfg, sort_keys=True, default=str)):
                    try:
                        s.finger_test(*rectangle)
                    except sgmgrasp.SgmGraspError as e:   # a refusal; an internal error is a bug
                        if e.code == SGG_EINTERNAL:
                            raise
                return "generated", None
        return "built", None
    except sgmgrasp.SgmGraspError as e:
        return "refused late", e


# ---- corrupt meshes ----

def box_vertices(half=0.02):
    return [(x, y, z) for z in (-half, half) for y in (-half, half) for x in (-half, half)]


BOX_FACES = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4), (2, 6, 7), (2, 7, 3),
             (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)]


def obj_text(vertices, faces):
    return "".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in vertices) + \
        "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces)


def ply_ascii(vertices, faces, nv=None, nf=None):
    head = (f"ply\nformat ascii 1.0\nelement vertex {len(vertices) if nv is None else nv}\nproperty float x\n"
            f"property float y\nproperty float z\nelement face {len(faces) if nf is None else nf}\n"
            "property list uchar int vertex_indices\nend_header\n")
    return head + "".join(f"{x} {y} {z}\n" for x, y, z in vertices) + "".join(f"3 {a} {b} {c}\n" for a, b, c in faces)


def ply_binary(vertices, faces, nv=None, nf=None):
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(vertices) if nv is None else nv}\n"
            f"property float x\nproperty float y\nproperty float z\nelement face {len(faces) if nf is None else nf}\n"
            "property list uchar int vertex_indices\nend_header\n").encode()
    body = b"".join(struct.pack("<3f", *v) for v in vertices)
    body += b"".join(struct.pack("<B3i", 3, *f) for f in faces)
    return head + body


def off_text(vertices, faces, nv=None, nf=None):
    return (f"OFF\n{len(vertices) if nv is None else nv} {len(faces) if nf is None else nf} 0\n"
            + "".join(f"{x} {y} {z}\n" for x, y, z in vertices) + "".join(f"3 {a} {b} {c}\n" for a, b, c in faces))


def stl_binary(vertices, faces, count=None):
    body = b"".join(struct.pack("<12fH", 0, 0, 0, *vertices[a], *vertices[b], *vertices[c], 0) for a, b, c in faces)
    return b"\0" * 80 + struct.pack("<I", len(faces) if count is None else count) + body


def mesh_case(index, seed):
    """(file name, bytes, what) of corrupt-mesh case `index`."""
    rng = random.Random(seed * 7_000_003 + index)
    v, f = box_vertices(), list(BOX_FACES)
    kind = rng.choice(["truncated", "nan", "inf", "bad_index", "empty", "degenerate", "lying", "random",
                       "bitflip", "huge", "negative_index", "valid"])
    fmt = rng.choice(["obj", "stl", "ply", "plyb", "off"])
    if kind in ("nan", "inf"):
        v = list(v)
        v[rng.randrange(8)] = (float(kind), 0.0, 0.0)
    if kind == "huge":
        scale = rng.choice([1e3, 1e6, 1e20, 1e30, 1e38])
        v = [(x * scale, y * scale, z * scale) for x, y, z in v]
    if kind == "degenerate":
        v = [(0.01, 0.01, 0.01)] * 8 if rng.random() < 0.5 else [(x, y, 0.0) for x, y, z in v]
    if kind in ("bad_index", "negative_index"):
        a, b, c = f[rng.randrange(len(f))]
        f[rng.randrange(len(f))] = (a, b, rng.choice([8, 77777, 2**31 - 1]) if kind == "bad_index" else -1 - rng.randrange(5))
    lying = kind == "lying"
    big = rng.choice([10**9, 2**31, 2**32 - 1, 2**63, len(v) + 1, 10**6])
    if fmt == "obj":
        data = obj_text(v, f).encode()
        name = "m.obj"
    elif fmt == "stl":
        safe = [tuple(abs(i) % 8 for i in t) if kind == "negative_index" else t for t in f]
        safe = [tuple(min(i, 7) for i in t) for t in safe]
        data = stl_binary(v, safe, count=(big if big < 2**32 else 2**32 - 1) if lying else None)
        name = "m.stl"
    elif fmt == "ply":
        data = ply_ascii(v, f, nv=big if lying and rng.random() < 0.5 else None,
                         nf=big if lying else None).encode()
        name = "m.ply"
    elif fmt == "plyb":
        try:
            data = ply_binary(v, f, nv=big if lying and rng.random() < 0.5 else None, nf=big if lying else None)
        except struct.error:
            data = ply_ascii(v, f).encode()
        name = "m.ply"
    else:
        data = off_text(v, f, nv=big if lying and rng.random() < 0.5 else None, nf=big if lying else None).encode()
        name = "m.off"
    if kind == "truncated":
        data = data[:rng.randrange(len(data))]
    if kind == "empty":
        data = b""
    if kind == "random":
        data = bytes(rng.randrange(256) for _ in range(rng.choice([1, 10, 100, 5000])))
        if name == "m.ply" and rng.random() < 0.5:
            data = b"ply\nformat ascii 1.0\n" + data + b"\nend_header\n"
    if kind == "bitflip":
        b = bytearray(data)
        for _ in range(rng.randint(1, 8)):
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
        data = bytes(b)
    return name, data, f"{kind} {fmt}"


def run_mesh(name, data):
    with tempfile.TemporaryDirectory(prefix="sgmgrasp_fuzz_") as d:
        with open(os.path.join(d, name), "wb") as fh:
            fh.write(data)
        cfg = dict(BASE, object_source="mesh_dir", mesh_dir=d, annotation={"candidates_per_object": 64})
        try:
            g = sgmgrasp.Generator(cfg)
        except sgmgrasp.SgmGraspError as e:
            if e.code not in (SGG_EMESH, SGG_EIO) or name not in e.message:
                raise AssertionError(f"a bad mesh must give SGG_EMESH/SGG_EIO naming the file, got {e!r}")
            return "refused", e
        with g:
            try:
                s = g.generate(1)
                _ = (s.left, s.mask, s.grasps)
            except sgmgrasp.SgmGraspError as e:
                if e.code != -8:
                    raise
                return "physics error", e
        return "loaded", None


# ---- the driver ----

def child(kind, index, seed, generate):
    if kind == "config":
        outcome, err = run_config(config_case(index, seed), generate)
    else:
        name, data, _what = mesh_case(index, seed)
        outcome, err = run_mesh(name, data)
    if err is not None and err.code == SGG_EINTERNAL:
        raise AssertionError(f"SGG_EINTERNAL: {err}")
    return outcome


def describe(kind, index, seed):
    if kind == "config":
        return json.dumps(config_case(index, seed), default=str)
    name, data, what = mesh_case(index, seed)
    return f"{what}, {name}, {len(data)} bytes: {data[:300]!r}{'...' if len(data) > 300 else ''}"


def run_forked(kind, index, seed, generate, timeout):
    read_fd, write_fd = os.pipe()
    pid = os.fork()
    if pid == 0:                                       # the child: never returns
        os.close(read_fd)
        signal.alarm(timeout)
        code, text = 0, ""
        try:
            text = child(kind, index, seed, generate)
        except BaseException as e:                     # noqa: BLE001 - reported to the parent
            code, text = 3, f"{type(e).__name__}: {e}"
        os.write(write_fd, text.encode(errors="replace")[:2000])
        os._exit(code)
    os.close(write_fd)
    chunks = []
    while True:
        chunk = os.read(read_fd, 4096)
        if not chunk:
            break
        chunks.append(chunk)
    os.close(read_fd)
    _, status = os.waitpid(pid, 0)
    text = b"".join(chunks).decode(errors="replace")
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        why = "hang (over %d s)" % timeout if sig == signal.SIGALRM else f"killed by {signal.Signals(sig).name}"
        return False, why
    if os.WEXITSTATUS(status) != 0:
        return False, text or f"exit status {os.WEXITSTATUS(status)}"
    return True, text


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--long", action="store_true", help="the make test-all size")
    parser.add_argument("--configs", type=int)
    parser.add_argument("--meshes", type=int)
    parser.add_argument("--generate-every", type=int, default=None,
                        help="generate a sample for every n-th valid config")
    parser.add_argument("--seed", type=int, default=int(os.environ.get("SGMGRASP_FUZZ_SEED", 12)))
    parser.add_argument("--timeout", type=int, default=120, help="seconds per case")
    parser.add_argument("--replay", help="kind:index, run in this process (a crash shows its trace)")
    args = parser.parse_args(argv)
    configs = args.configs if args.configs is not None else (4000 if args.long else 300)
    meshes = args.meshes if args.meshes is not None else (1500 if args.long else 150)
    every = args.generate_every or (2 if args.long else 10)
    if args.replay:
        kind, index = args.replay.split(":")
        print(describe(kind, int(index), args.seed))
        print(child(kind, int(index), args.seed, True))
        return 0
    started = time.perf_counter()
    failures, outcomes = [], {}
    cases = [("config", i) for i in range(configs)] + [("mesh", i) for i in range(meshes)]
    for kind, index in cases:
        ok, text = run_forked(kind, index, args.seed, index % every == 0, args.timeout)
        key = f"{kind}: {text.split(':')[0] if ok else 'FAILED'}"
        outcomes[key] = outcomes.get(key, 0) + 1
        if not ok:
            failures.append(f"{kind}:{index} (seed {args.seed}): {text}\n    input: {describe(kind, index, args.seed)}")
            print("FAILED", failures[-1], flush=True)
    seconds = time.perf_counter() - started
    print(f"fuzz: {len(cases)} cases in {seconds:.1f} s (seed {args.seed}): " +
          ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())))
    if failures:
        print(f"{len(failures)} FAILED; replay one with --replay kind:index --seed {args.seed}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
