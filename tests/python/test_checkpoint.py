"""Runs that survive being stopped: atomic checkpoints, exact resumption, refusals."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import torch

from conftest import TINY_CONFIG

from torch_data.checkpoint import (CheckpointMismatch, atomic_save, check_identity,
                                   load_checkpoint)
from torch_data.order import StepBatchSampler

STEPS = 40
# A tiny cached run of the cpu recipe: 16 training scenes, 4 held-out, batches of 2.
TINY_RUN = ['--recipe', 'cpu', '--config', json.dumps(TINY_CONFIG), '--crop', '96', '--cache', '16',
            '--val-samples', '4', '--batch-size', '2', '--steps', str(STEPS), '--eval-every',
            '10', '--checkpoint-every', '1', '--workers', '0', '--threads', '1',
            '--no-progress']


def test_step_batches_are_passes_of_permutations_and_resume_mid_pass():
    sampler = StepBatchSampler(10, 4, seed=7)
    batches = [batch for batch, _ in zip(iter(sampler), range(10))]
    flat = [index for batch in batches for index in batch]
    for start in range(0, 40, 10):
        assert sorted(flat[start:start + 10]) == list(range(10))   # each pass a permutation
    assert flat[:10] != flat[10:20]                                # passes differ
    resumed = StepBatchSampler(10, 4, seed=7, start_step=3)
    assert [batch for batch, _ in zip(iter(resumed), range(7))] == batches[3:]
    assert StepBatchSampler(10, 4, seed=7, rank=1).batch(0) != batches[0]
    assert StepBatchSampler(10, 4, seed=8).batch(0) != batches[0]
    with pytest.raises(ValueError, match='start_step'):
        StepBatchSampler(10, 4, start_step=-1)


def test_a_failed_write_leaves_the_previous_checkpoint(tmp_path, monkeypatch):
    path = tmp_path / 'checkpoint.pt'
    atomic_save({'format': 1, 'step': 1}, str(path))

    def torn_save(obj, stream):
        stream.write(b'half a checkpoint')
        raise OSError("disk full")
    monkeypatch.setattr(torch, 'save', torn_save)
    with pytest.raises(OSError, match='disk full'):
        atomic_save({'format': 1, 'step': 2}, str(path))
    monkeypatch.undo()
    assert load_checkpoint(str(path))['step'] == 1
    assert os.listdir(tmp_path) == ['checkpoint.pt']      # no temporary file left behind
    path.write_bytes(b'not a checkpoint')
    with pytest.raises(ValueError, match='cannot be read'):
        load_checkpoint(str(path))
    torch.save({'format': 0}, str(path))
    with pytest.raises(ValueError, match='format 0'):
        load_checkpoint(str(path))


def test_identity_differences_are_named():
    saved = {'recipe': {'lr': 0.003, 'zoom': (1.0, 1.0)}, 'world_size': 1}
    check_identity('c.pt', saved, {'recipe': {'lr': 0.003, 'zoom': [1.0, 1.0]},
                                   'world_size': 1})
    with pytest.raises(CheckpointMismatch) as error:
        check_identity('c.pt', saved, {'recipe': {'lr': 0.01, 'zoom': (1.0, 1.0)},
                                       'world_size': 2})
    assert 'recipe.lr: 0.003 in the checkpoint, 0.01 now' in str(error.value)
    assert 'world_size: 1 in the checkpoint, 2 now' in str(error.value)


def _train(out, *extra, wait=True):
    command = [sys.executable, '-m', 'torch_data.train', *TINY_RUN, '--out', str(out), *extra]
    env = dict(os.environ, OMP_NUM_THREADS='1')
    if wait:
        return subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def signal_at_step(process, path, step, signum):
    """Send ``signum`` to ``process`` once its checkpoint at ``path`` reaches ``step``; its
    (returncode, stderr) when it has ended."""
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and process.poll() is None:
        if path.exists() and load_checkpoint(str(path))['step'] >= step:
            process.send_signal(signum)
            break
        time.sleep(0.005)
    _, stderr = process.communicate(timeout=120)
    return process.returncode, stderr


def _stop_after(out, step, signum):
    """Start the tiny run in ``out``, send ``signum`` once its checkpoint reaches ``step``."""
    return signal_at_step(_train(out, wait=False), out / 'checkpoint.pt', step, signum)


def _final(out):
    return torch.load(out / 'final_statedict.pt', weights_only=True)


def _figures(out):
    history = json.loads((out / 'history.json').read_text())['history']
    return [(entry['steps'], entry['loss'], entry['correct'], entry['total'])
            for entry in history]


def test_killed_and_terminated_runs_resume_to_the_uninterrupted_parameters(tmp_path):
    whole = _train(tmp_path / 'whole')
    assert whole.returncode == 0, whole.stderr[-3000:]

    killed = tmp_path / 'killed'
    code, _ = _stop_after(killed, STEPS // 2, signal.SIGKILL)
    assert code == -signal.SIGKILL, "the run ended before it could be killed"
    stopped_at = load_checkpoint(str(killed / 'checkpoint.pt'))['step']
    assert STEPS // 2 <= stopped_at < STEPS
    resumed = _train(killed)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert f"resuming {killed / 'checkpoint.pt'} at step {stopped_at}" in resumed.stdout

    terminated = tmp_path / 'terminated'
    code, stderr = _stop_after(terminated, STEPS // 4, signal.SIGTERM)
    assert code == 128 + signal.SIGTERM, stderr[-3000:]
    assert 'the same command continues the run' in stderr
    # SIGTERM is acted on at the end of a step, after which the checkpoint is written.
    stopped_at = load_checkpoint(str(terminated / 'checkpoint.pt'))['step']
    assert STEPS // 4 <= stopped_at < STEPS
    again = _train(terminated, '--resume')
    assert again.returncode == 0, again.stderr[-3000:]

    expected = _final(tmp_path / 'whole')
    for out in (killed, terminated):
        state = _final(out)
        assert state.keys() == expected.keys()
        for name in expected:
            assert torch.equal(state[name], expected[name]), f"{out.name}: {name} differs"
        assert _figures(out) == _figures(tmp_path / 'whole')
    sittings = json.loads((killed / 'history.json').read_text())['sittings']
    assert sittings == 2

    # A finished run started again trains no further and reports the same final figure.
    finished = _train(killed)
    assert finished.returncode == 0, finished.stderr[-3000:]
    assert f"at step {STEPS}" in finished.stdout
    assert torch.equal(_final(killed)['conv1.weight'], expected['conv1.weight'])


def test_a_checkpoint_of_another_run_is_refused_with_the_difference_named(tmp_path):
    out = tmp_path / 'run'
    code, _ = _stop_after(out, 2, signal.SIGKILL)
    assert code == -signal.SIGKILL
    other_lr = _train(out, '--lr', '0.01')
    assert other_lr.returncode != 0
    assert 'recipe.lr: 0.003 in the checkpoint, 0.01 now' in other_lr.stderr
    other_seed = _train(out, '--seed', '5')
    assert other_seed.returncode != 0 and 'training_set.seed: 0 in the checkpoint, 5 now' \
        in other_seed.stderr
    missing = _train(tmp_path / 'empty', '--resume')
    assert missing.returncode != 0 and 'holds no checkpoint' in missing.stderr
    # --fresh starts again from step 0 in the same folder.
    fresh = _train(out, '--fresh', '--lr', '0.01')
    assert fresh.returncode == 0, fresh.stderr[-3000:]
    assert 'resuming' not in fresh.stdout


def test_a_changed_training_set_is_refused_by_its_hash(tmp_path):
    out = tmp_path / 'run'
    code, _ = _stop_after(out, 2, signal.SIGKILL)
    assert code == -signal.SIGKILL
    path = out / 'checkpoint.pt'
    state = load_checkpoint(str(path))
    state['identity']['pool_hashes'][0]['training'] = '0' * 64   # as if the bytes had changed
    atomic_save(state, str(path))
    refused = _train(out)
    assert refused.returncode != 0
    assert 'pool_hashes.0.training' in refused.stderr.replace("'", '')
    # Accepted on purpose, the run goes on; the change is recorded with both hashes, and the
    # next sitting resumes without the flag on the data it now has.
    accepted = _train(out, '--accept-data-change', 'regenerated on another CPU')
    assert accepted.returncode == 0, accepted.stderr[-3000:]
    identity = load_checkpoint(str(path))['identity']
    change, = identity['data_changes']
    assert change['reason'] == 'regenerated on another CPU' and change['step'] == state['step']
    assert change['pool_hashes_before'][0]['training'] == '0' * 64
    assert change['pool_hashes_after'] == identity['pool_hashes'] != state['identity']['pool_hashes']
    again = _train(out)
    assert again.returncode == 0, again.stderr[-3000:]
    assert len(load_checkpoint(str(path))['identity']['data_changes']) == 1
    # It accepts other data, never another run: a changed recipe is still refused.
    other = _train(out, '--accept-data-change', 'x', '--lr', '0.01')
    assert other.returncode != 0 and 'recipe.lr' in other.stderr


def test_a_new_library_version_with_the_same_data_resumes():
    saved = {'library_version': '0.9.0', 'pool_hashes': [{'training': 'ab'}]}
    check_identity('c.pt', saved, {'library_version': '0.9.1',
                                   'pool_hashes': [{'training': 'ab'}]})
    with pytest.raises(CheckpointMismatch, match='pool_hashes.0.training'):
        check_identity('c.pt', saved, {'library_version': '0.9.0',
                                       'pool_hashes': [{'training': 'cd'}]})


def test_a_checkpoint_from_before_an_added_field_resumes_at_that_fields_old_value():
    # Runs begun before ``inputs`` existed trained on depth: they resume as depth runs, and only
    # as depth runs.
    saved = {'recipe': {'lr': 0.003}, 'training_set': {'seed': 0}}
    check_identity('c.pt', saved, {'recipe': {'lr': 0.003, 'inputs': 'depth'},
                                   'training_set': {'seed': 0, 'inputs': 'depth'}})
    with pytest.raises(CheckpointMismatch) as error:
        check_identity('c.pt', saved, {'recipe': {'lr': 0.003, 'inputs': 'rgbd'},
                                       'training_set': {'seed': 0, 'inputs': 'rgbd'}})
    assert "recipe.inputs: 'depth' in the checkpoint, 'rgbd' now" in str(error.value)
