"""The outside-shape sets (torch_data.outside): pybullet_data's meshes, linked, loaded through
mesh_dir and scored with GG-CNN's rule; and the target-map ceiling on hand-made cases."""
import glob
import json
import os

import numpy as np
import pytest
import torch

import sgmgrasp
from conftest import OracleModel, load_benchmark
from torch_data.evaluation import target_ceiling
from torch_data.outside import OUTSIDE_SETS, mesh_folder, outside_dataset, pybullet_data_path, score_outside
from torch_data.recipes import RECIPES
from torch_data.targets import draw_targets, grasp_to_rectangle

torch.set_num_threads(1)


def test_mesh_folders_link_every_file_of_a_set_and_nothing_else(tmp_path):
    for name, spec in OUTSIDE_SETS.items():
        folder = mesh_folder(name, str(tmp_path))
        links = sorted(os.listdir(folder))
        assert len(links) == len(spec['files'])
        assert all(os.path.isfile(os.path.join(folder, link)) for link in links)
        assert mesh_folder(name, str(tmp_path)) == folder     # idempotent
    # random_urdfs is every compound object of pybullet_data but the one the library refuses.
    data = pybullet_data_path()
    every = {os.path.relpath(path, data) for path in glob.glob(os.path.join(data, 'random_urdfs', '*', '*.obj'))}
    left_out = every - set(OUTSIDE_SETS['random_urdfs']['files'])
    assert set(OUTSIDE_SETS['random_urdfs']['files']) <= every and left_out == {'random_urdfs/168/168.obj'}
    refused = tmp_path / 'refused'
    refused.mkdir()
    os.symlink(os.path.join(data, 'random_urdfs/168/168.obj'), refused / '168.obj')
    with pytest.raises(sgmgrasp.SgmGraspError, match="corrupt"):
        sgmgrasp.Generator({'object_source': 'mesh_dir', 'mesh_dir': str(refused)})
    with pytest.raises(ValueError, match="outside set"):
        mesh_folder('ycb', str(tmp_path))
    with sgmgrasp.Generator({'object_source': 'mesh_dir', 'mesh_dir': mesh_folder('household', str(tmp_path)),
                             'mesh_normalize_size': 0.1}) as g:
        assert g.mesh_count == len(OUTSIDE_SETS['household']['files'])
    assert os.path.isdir(os.path.join(pybullet_data_path(), 'random_urdfs'))


def test_outside_scenes_hold_one_normalised_mesh_and_are_scored(tmp_path):
    recipe = RECIPES['cpu']
    dataset = outside_dataset('random_urdfs', recipe, 3, str(tmp_path))
    assert dataset.split == 'test' and dataset.sources == {'families': 0.0, 'random': 0.0, 'meshes': 1.0}
    dataset.output, dataset.length = 'full', 2
    for item in dataset:
        assert item['num_objects'] == 1 and bool(item['object_is_mesh'][0])
        assert item['x'].shape == (1, recipe.crop, recipe.crop)
    # Scored: the first 3 scenes of the set's stream of seed 3, each once. A model answering
    # with those scenes' own target maps scores exactly their sharp ceiling; one answering
    # with zero maps detects nothing.
    household = outside_dataset('household', recipe, 3, str(tmp_path))
    items = [household.get(index) for index in range(3)]
    ceiling = target_ceiling(items, (0,))[0]
    assert ceiling > 0, "the check needs a scene whose labels score"
    oracle = score_outside(OracleModel(items), recipe, ['household'], 3, 3, str(tmp_path),
                           workers=0, progress=False)
    r = oracle['household']
    assert (r['correct'], r['total'], r['iou_success']) == (ceiling, 3, ceiling / 3)
    assert r['ceiling_sharp'] == ceiling / 3 and r['ceiling_blurred'] <= 1
    zero = score_outside(OracleModel([]), recipe, ['household'], 3, 3, str(tmp_path), workers=0,
                         progress=False)['household']
    assert (zero['correct'], zero['total'], zero['iou_success']) == (0, 3, 0.0)
    assert zero['ceiling_sharp'] == r['ceiling_sharp']   # the same scenes
    json.dumps(oracle)   # what history.json stores


def _item(rects, size=64):
    maps = draw_targets(rects, (size, size))
    grasps = np.zeros((4, 4, 2), dtype=np.float32)
    grasps[:len(rects)] = rects
    item = {k: torch.from_numpy(m[None]) for k, m in zip(('pos', 'cos', 'sin', 'width'), maps)}
    item.update(grasps=torch.from_numpy(grasps), num_grasps=torch.tensor(len(rects)))
    return item


def test_target_ceiling_scores_a_lone_rectangle_and_misses_without_a_target():
    # One 30 x 10 px rectangle: its own sharp maps detect it; a sample whose maps are drawn
    # for a rectangle elsewhere, rotated 90 degrees, does not match its ground truth.
    lone = _item([grasp_to_rectangle(32.0, 32.0, 0.3, 30.0, 10.0)])
    wrong = _item([grasp_to_rectangle(20.0, 40.0, 0.3 + np.pi / 2, 30.0, 10.0)])
    wrong['grasps'] = lone['grasps']
    assert target_ceiling([lone], (0,)) == {0: 1}
    assert target_ceiling([lone, wrong], (0, 2.0)) == {0: 1, 2.0: 1}


def test_random_objects_benchmark_compares_the_fractions_on_the_same_scenes(tmp_path, capsys):
    rows = load_benchmark('random_objects').main(['--fractions', '0', '0.5', '--steps', '2', '--cache', '4', '--val-samples', '2',
                        '--outside-scenes', '2', '--workers', '0', '--out', str(tmp_path)])
    printed = capsys.readouterr().out
    assert 'held-out families' in printed and 'random_urdfs' in printed and '50%' in printed
    assert [fraction for fraction, _ in rows] == [0.0, 0.5]
    # The same held-out and outside scenes for both: the labels' own ceilings agree.
    a, b = (summary['outside'] for _, summary in rows)
    assert all(a[name]['ceiling_sharp'] == b[name]['ceiling_sharp'] for name in OUTSIDE_SETS)
    assert json.loads((tmp_path / 'random_objects.json').read_text())[1]['random_fraction'] == 0.5
