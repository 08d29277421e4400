import json
import os
import shutil
import signal
import subprocess
import sys

import pytest

import sgmgrasp  # noqa: F401  (the binding make test builds; its absence is a failure)
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import dist_worker  # noqa: E402
from conftest import TINY_CONFIG  # noqa: E402
TORCHRUN = shutil.which('torchrun', path=os.path.dirname(sys.executable)) or \
    shutil.which('torchrun')


@pytest.mark.skipif(TORCHRUN is None, reason="torchrun is not installed")
def test_two_ranks_two_workers_union_equals_single_process(tmp_path):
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
    single = RcStreamDataset(3, length=dist_worker.LENGTH, crop=96, config=TINY_CONFIG)
    expected = {index: dist_worker.checksum(single.get(index)) for index in range(len(single))}
    assert {index: value for r in ranks for index, value in r['seen']} == expected


def _torchrun(*arguments, wait=True):
    env = dict(os.environ, OMP_NUM_THREADS='1')
    command = [TORCHRUN, '--standalone', '--nproc_per_node', '2', *arguments]
    if wait:
        return subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


@pytest.mark.skipif(TORCHRUN is None, reason="torchrun is not installed")
def test_ddp_training_matches_one_process_on_the_union_of_the_ranks_batches(tmp_path):
    import dist_train_worker as worker
    from test_train import synthetic_samples
    from torch_data.folders import collate_grasps
    from torch_data.cache import make_loader
    from torch_data.models import GGCNN
    from torch_data.training import train
    out = tmp_path / 'ddp.json'
    result = _torchrun(os.path.join(HERE, 'dist_train_worker.py'), str(out))
    assert result.returncode == 0, result.stderr[-4000:]
    saved = json.loads(out.read_text())
    ranks = sorted(saved['ranks'], key=lambda r: r['rank'])
    # DistributedDataParallel keeps the replicas identical, bit for bit.
    assert ranks[0]['parameters'] == ranks[1]['parameters']
    # Each rank read its own share: no sample index on both ranks, every step full.
    seen = [{i for batch in r['seen'] for i in batch} for r in ranks]
    assert not seen[0] & seen[1]
    assert [len(r['seen']) for r in ranks] == [worker.STEPS] * 2
    # The held-out set sharded over the ranks scores as rank 0 scoring all of it alone.
    assert saved['sharded'] == saved['alone'] and saved['sharded']['total'] == worker.HELD_OUT

    # One process, batches of 2 x BATCH: at each step rank 0's samples then rank 1's.
    samples = {int(item['index']): item for item in synthetic_samples(worker.SAMPLES)}
    union = [collate_grasps([samples[i] for r in ranks for i in r['seen'][step]])
             for step in range(worker.STEPS)]
    torch.manual_seed(0)
    model = GGCNN()
    train(model, lambda step: iter(union[step:]), make_loader(synthetic_samples(worker.HELD_OUT, seed=1), 2, 0),
          epochs=1, batches_per_epoch=worker.STEPS, lr=3e-3, progress=False)
    single = torch.cat([p.detach().flatten() for p in model.parameters()])
    # The mean of the ranks' mean gradients is the mean over the union up to float rounding
    # (another summation order), which Adam's few steps keep within 1e-5.
    torch.testing.assert_close(torch.tensor(ranks[0]['parameters']), single, rtol=0,
                               atol=1e-5)


SMALL_RUN = ['--recipe', 'cpu', '--config', json.dumps(TINY_CONFIG), '--crop', '96',
             '--cache', '16', '--val-samples', '6', '--batch-size', '2', '--steps', '12',
             '--eval-every', '6', '--checkpoint-every', '1', '--workers', '0', '--threads', '1',
             '--no-progress']


@pytest.mark.skipif(TORCHRUN is None, reason="torchrun is not installed")
def test_torchrun_training_resumes_to_the_uninterrupted_parameters(tmp_path):
    from test_checkpoint import signal_at_step
    from torch_data.checkpoint import load_checkpoint
    whole = _torchrun('-m', 'torch_data.train', *SMALL_RUN, '--out', str(tmp_path / 'whole'))
    assert whole.returncode == 0, whole.stderr[-4000:]
    history = json.loads((tmp_path / 'whole' / 'history.json').read_text())
    assert history['world_size'] == 2 and history['final']['total'] == 6
    assert history['generated'] == {'held_out': 6, 'training': 16}

    stopped = tmp_path / 'stopped'
    process = _torchrun('-m', 'torch_data.train', *SMALL_RUN, '--out', str(stopped), wait=False)
    path = stopped / 'checkpoint.pt'
    code, _ = signal_at_step(process, path, 6, signal.SIGTERM)
    assert code != 0, "the run ended before it could be stopped"
    assert 6 <= load_checkpoint(str(path))['step'] < 12
    resumed = _torchrun('-m', 'torch_data.train', *SMALL_RUN, '--out', str(stopped))
    assert resumed.returncode == 0, resumed.stderr[-4000:]
    expected = torch.load(tmp_path / 'whole' / 'final_statedict.pt', weights_only=True)
    state = torch.load(stopped / 'final_statedict.pt', weights_only=True)
    assert all(torch.equal(state[name], expected[name]) for name in expected)
