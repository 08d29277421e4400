"""benchmarks/table2.py --tiny --device cpu: the GPU run's code path end to end (pools, five
models side by side, scoring, Table II, JSON), its pool's first scenes byte for byte as
generated here, its scoring counted exactly, and --device cuda refused at once without CUDA."""
import json
import types

import numpy as np
import pytest
import torch

from conftest import OracleModel, load_benchmark
from torch_data.recipes import RECIPES
from torch_data.targets import TARGET_MAPS, draw_targets, grasp_to_rectangle

# sha256 prefixes of the first three training-pool items (x, target maps, grasps), computed on
# this project's 2-core machine at ed6d01b; the full run's pool starts with the same scenes, so
# its JSON's pool_hashes must equal these on any machine. They change only with the output bytes.
POOL_HASHES = ['56128da471ef9501', '26cecb9323e547f6', 'f21ccee6227393ef']


def test_tiny_run_prints_table_ii_and_writes_its_json(tmp_path, capsys):
    path = tmp_path / 'table2.json'
    result = load_benchmark('table2').main(['--tiny', '--device', 'cpu', '--workers', '2', '--json', str(path)])
    printed = capsys.readouterr().out
    assert 'average' in printed and 'paper 81.8%' in printed and '2636/3080' in printed
    saved = json.loads(path.read_text())
    assert saved['device'].startswith('cpu')
    assert len(saved['commit']) == 40 or saved['commit'] == 'unknown'
    assert set(saved['phases_s']) == {'generation', 'training', 'scoring'}
    assert [r['run'] for r in saved['runs']] == [1, 2, 3, 4, 5]
    assert [point['steps'] for point in saved['curve']] == [2, 4] and len(saved['curve'][0]['success']) == 5
    assert saved['stopped_at_step'] is None
    for run, success in zip(saved['runs'], saved['curve'][-1]['success']):
        # The last curve point scored the final models on the same first scenes (--tiny's
        # curve_samples is its test_per_split).
        rate = run['correct'] / run['total'] if run['total'] else 0.0
        assert success == rate and run['percent'] == 100 * rate and len(run['test_families']) == 10
    assert saved['pool_hashes'] == POOL_HASHES
    assert (tmp_path / 'table2.log').read_text().count('\n') >= 8
    assert result['average_percent'] == pytest.approx(sum(r['percent'] for r in saved['runs']) / 5)


def test_pool_hashes_are_the_streams_own_items_whatever_the_workers():
    # What POOL_HASHES stands for: the pool's first scenes are items 0, 1, 2 of its stream, the
    # same generated here in this process and on three DataLoader workers.
    script = load_benchmark('table2')
    recipe = RECIPES['paper']
    items = [script.pool_dataset('train', recipe).get(index) for index in range(3)]
    direct = {key: torch.stack([item[key] for item in items]) for key in ('x',) + TARGET_MAPS + ('grasps',)}
    assert [script.item_hash(direct, i) for i in range(3)] == POOL_HASHES
    pooled, families, _ = script.generate_pool('train', 3, recipe, workers=3)
    assert [script.item_hash(pooled, i) for i in range(3)] == POOL_HASHES
    assert families.tolist() == [int(item['family']) for item in items]


def synthetic_pool(count, size=64):
    """``count`` held-out scenes, one 30 x 10 px rectangle each (its maps score themselves),
    distinct noise as the input, in the pool's tensors."""
    rng = np.random.default_rng(0)
    items = []
    for index in range(count):
        rect = grasp_to_rectangle(32.0, 28.0 + index % 9, 0.3 * index, 30.0, 10.0)
        item = dict(zip(TARGET_MAPS, (torch.from_numpy(m[None]) for m in draw_targets([rect], (size, size)))))
        grasps = np.zeros((2, 4, 2), dtype=np.float32)
        grasps[0] = rect
        item.update(x=torch.from_numpy(rng.standard_normal((1, size, size)).astype(np.float32)),
                    grasps=torch.from_numpy(grasps), num_grasps=torch.tensor(1))
        items.append(item)
    return items, {key: torch.stack([item[key] for item in items]) for key in items[0]}


def test_score_counts_each_splits_first_held_out_scenes_exactly():
    script = load_benchmark('table2')
    items, pool = synthetic_pool(20)
    oracle, blind = OracleModel(items), OracleModel([])

    class Five:
        """Split 4 (index 3) detects nothing; the others answer with each scene's own maps."""
        def predict(self, x):
            maps = [(blind if run == 3 else oracle)(x[run]) for run in range(script.RUNS)]
            return tuple(torch.stack([m[k] for m in maps]) for k in range(4))

    chosen = [torch.arange(20), torch.tensor([3, 5]), torch.tensor([], dtype=torch.long),
              torch.tensor([7, 1, 4]), torch.arange(20).flip(0)]
    serial = types.SimpleNamespace(map=lambda function, jobs: [function(job) for job in jobs])
    for round_jobs in (1, 100):
        # 18 scenes at most a split, in chunks of 16: each scene of a split counted once.
        assert script.score(Five(), pool, chosen, 'cpu', 18, serial, round_jobs) == \
            [[18, 18], [2, 2], [0, 0], [0, 3], [18, 18]]


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cuda_without_cuda_fails_at_once():
    with pytest.raises(SystemExit, match="no CUDA device is available"):
        load_benchmark('table2').main(['--device', 'cuda'])


def test_five_models_train_as_five_ggcnns():
    # One batched step equals five separate GG-CNN steps (the same loss, Adam elementwise).
    script = load_benchmark('table2')
    five = script.FiveModels('cpu', seeds=range(5))
    x = torch.randn(5, 2, 1, 96, 96)
    targets = [torch.rand(5, 2, 1, 96, 96) for _ in range(4)]
    separate = []
    for k in range(5):
        torch.manual_seed(k)
        model = script.GGCNN()
        loss = model.compute_loss(x[k], [t[k] for t in targets])['loss']
        optimiser = torch.optim.Adam(model.parameters(), lr=1e-3)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        separate.append((float(loss.detach()), model))
    total, per_model = five.loss(x, targets)
    optimiser = torch.optim.Adam(list(five.params.values()), lr=1e-3)
    optimiser.zero_grad()
    total.backward()
    optimiser.step()
    for k, (loss, model) in enumerate(separate):
        assert float(per_model[k]) == pytest.approx(loss, rel=1e-5)
        for name, parameter in model.named_parameters():
            torch.testing.assert_close(five.params[name][k], parameter.detach(), rtol=1e-5, atol=1e-6)
