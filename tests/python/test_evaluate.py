"""Scoring any checkpoint (python -m torch_data.evaluate) and the shipped models."""

import json
import os

import pytest
import torch

from conftest import load_benchmark
from conftest import TINY_CONFIG
from test_checkpoint import STEPS, _train
from torch_data.evaluate import main as evaluate
from torch_data.models import GGCNN
from torch_data.pretrained import load_pretrained, shipped_models


def test_a_training_checkpoint_scores_as_its_run_scored_it(tmp_path):
    out = tmp_path / 'run'
    trained = _train(out)
    assert trained.returncode == 0, trained.stderr[-3000:]
    final = json.loads((out / 'history.json').read_text())['final']
    for source in (str(out / 'checkpoint.pt'), str(out / 'final_statedict.pt')):
        result = evaluate([source, '--recipe', 'cpu', '--config', json.dumps(TINY_CONFIG),
                           '--crop', '96', '--val-samples', '4', '--outside-scenes', '0', '--workers', '0',
                           '--no-progress', '--json', str(tmp_path / 'score.json')])
        assert (result['held_out']['correct'], result['held_out']['total']) == \
            (final['correct'], final['total']) and final['total'] == 4
        assert json.loads((tmp_path / 'score.json').read_text())['recipe'] == 'cpu'
    with pytest.raises(SystemExit, match="trained with recipe 'cpu', not 'paper'"):
        evaluate([str(out / 'checkpoint.pt'), '--recipe', 'paper', '--outside-scenes', '0'])
    with pytest.raises(SystemExit, match='plain state dict'):
        evaluate([str(out / 'final_statedict.pt'), '--outside-scenes', '0'])
    with pytest.raises(SystemExit, match='no such file'):
        evaluate([str(tmp_path / 'missing.pt')])

    # The run's results as benchmarks/collect_run.py commits them: the curve with its counts.
    collected, written = load_benchmark('collect_run').collect(
        'run', runs=str(tmp_path), results=str(tmp_path / 'results'), plots=str(tmp_path))
    history = json.loads((out / 'history.json').read_text())['history']
    assert collected['finished'] and collected['steps'] == collected['steps_planned'] == STEPS
    assert [(p['steps'], p['correct'], p['total']) for p in collected['curve']] == \
        [(h['steps'], h['correct'], h['total']) for h in history] and len(history) == 4
    assert collected['recipe'] == 'cpu' and collected['held_out']['scenes'] == 4
    assert sorted(os.path.basename(path) for path in written) == ['run_run.json',
                                                                  'run_run_curves.png']


def test_shipped_models_load_strictly_into_ggcnn_with_their_card(tmp_path):
    torch.manual_seed(3)
    model = GGCNN(filter_sizes=(32,) * 6)
    torch.save(model.state_dict(), tmp_path / 'tiny.pt')
    card = {'recipe': 'cpu', 'data': '16 scenes', 'steps': 40, 'figures': {}, 'commit': 'x'}
    (tmp_path / 'tiny.json').write_text(json.dumps(card))
    (tmp_path / 'orphan.json').write_text(json.dumps(card))         # a card without weights
    assert shipped_models(str(tmp_path)) == ('tiny',)
    loaded, loaded_card = load_pretrained('tiny', str(tmp_path))
    assert loaded_card == card and not loaded.training
    assert all(torch.equal(a, b) for a, b in zip(loaded.state_dict().values(),
                                                 model.state_dict().values()))
    with pytest.raises(ValueError, match="no shipped model 'other'; shipped: tiny"):
        load_pretrained('other', str(tmp_path))
    (tmp_path / 'tiny.json').write_text(json.dumps({'recipe': 'cpu'}))
    with pytest.raises(ValueError, match='lacks data, steps, figures, commit'):
        load_pretrained('tiny', str(tmp_path))
    # A state dict of another network does not load into GG-CNN.
    torch.save({'weight': torch.zeros(3)}, tmp_path / 'tiny.pt')
    (tmp_path / 'tiny.json').write_text(json.dumps(card))
    with pytest.raises(KeyError):
        load_pretrained('tiny', str(tmp_path))


def test_a_state_dicts_recipe_sees_what_its_network_takes(tmp_path):
    from torch_data.evaluate import load_model
    for channels, inputs in ((1, 'depth'), (3, 'rgb'), (4, 'rgbd')):
        torch.save(GGCNN(input_channels=channels).state_dict(), tmp_path / 'net.pt')
        model, recipe = load_model(str(tmp_path / 'net.pt'), 'cpu')
        assert model.conv1.in_channels == channels and recipe.inputs == inputs
    torch.save(GGCNN(input_channels=2).state_dict(), tmp_path / 'net.pt')
    with pytest.raises(SystemExit, match='2 input channels'):
        load_model(str(tmp_path / 'net.pt'), 'cpu')
