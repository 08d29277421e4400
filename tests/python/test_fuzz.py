"""The fuzz target (tests/fuzz/fuzz_sgmgrasp.py) at its quick size: 600 random configs and
300 corrupt meshes, each in a forked child, so that a crash is a failure with its input.
`make test-all` runs the long size (make test-fuzz-long)."""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_fuzz_quick():
    r = subprocess.run([sys.executable, os.path.join(ROOT, "tests", "fuzz", "fuzz_sgmgrasp.py"),
                        "--configs", "600", "--meshes", "300", "--generate-every", "4"],
                       capture_output=True, text=True, timeout=600)
    print(r.stdout[-4000:])
    assert r.returncode == 0, r.stdout[-8000:] + r.stderr[-4000:]
    assert "fuzz: 900 cases" in r.stdout
