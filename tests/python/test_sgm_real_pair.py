import pathlib
import subprocess
import sys

import numpy as np

from conftest import load_benchmark

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "benchmarks" / "sgm_real_pair.py"



def test_scores_follow_evaldisp_on_constructed_estimates():
    bench = load_benchmark('sgm_real_pair')
    gt = np.full((10, 100), 20.0, np.float32)
    gt[0, :] = np.inf  # no ground truth: not evaluated
    estimate = gt.copy()
    estimate[1, 70:80] = 0.0    # 10 invalid
    estimate[2, 70:75] = 21.5   # 5 off by 1.5: bad-1, not bad-2
    estimate[3, 70:72] = 25.0   # 2 off by 5: bad-1 and bad-2
    estimate[4, :64] = 0.0      # the left strip is not evaluated
    s = bench.score(estimate, gt)
    evaluated = 9 * (100 - bench.DISPARITIES)
    assert s["evaluated"] == evaluated
    assert s["density"] == (evaluated - 10) / evaluated
    assert s["bad1"] == 7 / (evaluated - 10)
    assert s["bad2"] == 2 / (evaluated - 10)
    assert s["totbad2"] == 12 / evaluated


def test_the_benchmark_prints_every_matcher_on_the_real_pair():
    out = subprocess.run([sys.executable, str(SCRIPT), "--rounds", "1"], capture_output=True, text=True,
                         check=True, timeout=300).stdout
    rows = [line for line in out.splitlines() if line.startswith("| ours") or line.startswith("| OpenCV")]
    assert len(rows) == len(load_benchmark('sgm_real_pair').MATCHERS)
    for row in rows:
        density = float(row.split("|")[3].strip().rstrip(" %"))
        assert 90 < density < 100, row  # every matcher matches most of the real pair
