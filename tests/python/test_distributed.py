import json
import os
import shutil
import subprocess
import sys

import pytest

import sgmgrasp  # noqa: F401  (the binding make test builds; its absence is a failure)

HERE = os.path.dirname(os.path.abspath(__file__))
TORCHRUN = shutil.which('torchrun', path=os.path.dirname(sys.executable)) or \
    shutil.which('torchrun')


@pytest.mark.skipif(TORCHRUN is None, reason="torchrun is not installed")
def test_two_ranks_two_workers_union_equals_single_process(tmp_path):
    sys.path.insert(0, HERE)
    import dist_worker
    out = tmp_path / 'seen.json'
    env = dict(os.environ)
    env['OMP_NUM_THREADS'] = '1'
    result = subprocess.run([TORCHRUN, '--standalone', '--nproc_per_node', '2',
                             os.path.join(HERE, 'dist_worker.py'), str(out)],
                            env=env, capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stderr[-4000:]
    ranks = json.loads(out.read_text())
    assert sorted(r['rank'] for r in ranks) == [0, 1]
    indices = [index for r in ranks for index, _ in r['seen']]
    assert len(indices) == len(set(indices)), "an index was produced twice"
    assert sorted(indices) == list(range(dist_worker.LENGTH))
    assert [r['len'] for r in ranks] == [len(r['seen']) for r in ranks]

    from torch_data.dataset import RcStreamDataset
    single = RcStreamDataset(3, length=dist_worker.LENGTH, crop=96, config=dist_worker.SMALL)
    expected = {index: dist_worker.checksum(single.get(index)) for index in range(len(single))}
    assert {index: value for r in ranks for index, value in r['seen']} == expected
