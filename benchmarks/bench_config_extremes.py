"""The worst case of each documented range: one sample (seed 0, the defaults otherwise,
640x480) with each field of the parameter table at its minimum and at its maximum, each in
its own process with a time limit; prints the slowest first. Not part of make test.

    .venv/bin/python benchmarks/bench_config_extremes.py --timeout 120
    .venv/bin/python benchmarks/bench_config_extremes.py --fields focal_px supersampling
"""
import argparse
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "python"))

CHILD = """
import json, sys, time, sgmgrasp
cfg = json.loads(sys.argv[1])
t = time.perf_counter()
with sgmgrasp.Generator(cfg) as g:
    s = g.generate(0)
    print(json.dumps({"seconds": time.perf_counter() - t, "annotate_ms": s.info.ms_annotate,
                      "physics_ms": s.info.ms_physics, "render_ms": s.info.ms_render,
                      "match_ms": s.info.ms_match, "grasps": int(s.info.grasp_count)}))
"""


def main(argv=None):
    from test_config_table import FIELDS, as_field, stage_config   # the walk's own helpers
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--timeout", type=float, default=120.0, help="seconds per case")
    p.add_argument("--fields", nargs="*", help="only these fields")
    p.add_argument("--json", help="write the results here")
    args = p.parse_args(argv)
    rows = []
    for name in sorted(args.fields or FIELDS):
        lo, hi, _ = FIELDS[name]
        for which, bound in (("min", lo), ("max", hi)):
            if name == "object_source" and which == "max":
                continue                                    # needs a mesh directory
            cfg = stage_config(name, as_field(name, bound))
            started = time.perf_counter()
            try:
                r = subprocess.run([sys.executable, "-c", CHILD, json.dumps(cfg)], capture_output=True,
                                   text=True, timeout=args.timeout)
                if r.returncode == 0:
                    result = json.loads(r.stdout.strip().splitlines()[-1])
                else:
                    result = {"seconds": time.perf_counter() - started,
                              "error": (r.stderr.strip().splitlines() or ["exit %d" % r.returncode])[-1][:160]}
            except subprocess.TimeoutExpired:
                result = {"seconds": args.timeout, "error": f"over {args.timeout:.0f} s"}
            rows.append({"field": name, "at": which, "value": bound, **result})
            print(f"{name:36s} {which} {bound:<12g} {result['seconds']:8.2f} s  {result.get('error', '')}", flush=True)
    rows.sort(key=lambda r: -r["seconds"])
    print("\nslowest:")
    for r in rows[:15]:
        extra = r.get("error") or ", ".join(f"{k} {r[k]:.0f}" for k in ("physics_ms", "render_ms", "match_ms", "annotate_ms"))
        print(f"  {r['field']} = {r['value']:g} ({r['at']}): {r['seconds']:.1f} s  [{extra}]")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
