"""benchmarks/table2.py --tiny --device cpu: the GPU run's code path end to end (pools, five
models side by side, scoring, Table II, JSON), its pool's first scenes byte for byte as
generated here, and --device cuda refused at once without CUDA."""
import json

import pytest
import torch

from conftest import load_benchmark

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
    for run in saved['runs']:
        assert 0 <= run['correct'] <= run['total'] and len(run['test_families']) == 10
    assert [point['steps'] for point in saved['curve']] == [2, 4] and len(saved['curve'][0]['success']) == 5
    assert saved['pool_hashes'] == POOL_HASHES
    assert (tmp_path / 'table2.log').read_text().count('\n') >= 8
    assert result['average_percent'] == pytest.approx(sum(r['percent'] for r in saved['runs']) / 5)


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
