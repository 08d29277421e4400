"""benchmarks/scene_experiments.py end to end at a tiny size, and its geometry measures
(wall distance, what a predicted rectangle's fingers meet) on generated bin scenes."""
import json

import numpy as np
import pytest
import torch

import sgmgrasp
from conftest import SMALL_CONFIG, TINY_CONFIG, OracleModel, load_benchmark
from torch_data.dataset import RcStreamDataset
from torch_data.evaluation import detect_grasps, post_process_output, target_ceiling
from torch_data.targets import TARGET_MAPS

torch.set_num_threads(1)
SMALL = {**TINY_CONFIG, 'matcher': 'none'}


def test_wall_distance_and_finger_blockers_in_the_bin():
    script = load_benchmark('scene_experiments')
    with sgmgrasp.Generator({**SMALL, 'use_bin': 1, 'camera_tilt_max_bin_deg': 0.0}) as g:
        checked = 0
        for seed in range(6):
            s = g.generate(seed)
            distance = script.wall_distance(s, 1)
            centre = s.objects[0]['pose_world'][:2, 3]
            # The closest point is no farther from a wall than the object's centre.
            assert -0.005 < distance <= min(script.BIN_INNER[0] / 2 - abs(centre[0]),
                                            script.BIN_INNER[1] / 2 - abs(centre[1])) + 1e-6
            for grasp in s.grasps:   # a label's rectangle at the ground truth under its centre
                row, col = int(round(grasp['center_y'])), int(round(grasp['center_x']))
                blocker = script.blocker_of(s, (row, col, float(grasp['angle']), float(grasp['opening'])))
                assert blocker in (None, 1, 'none')   # never a wall, the support or another object
                checked += 1
        # A rectangle along the middle row centred on the floor 6 px from the left wall, one end
        # on the wall: that finger comes down on the wall.
        row = np.asarray(s.mask)[60]
        walls = np.nonzero(row == sgmgrasp.MASK_BIN)[0]
        inner_edge = int(walls[walls < 80].max())               # the left wall's inner edge
        centre = inner_edge + 6
        assert row[centre] == sgmgrasp.MASK_SUPPORT             # bin floor
        assert script.blocker_of(s, (60, centre, 0.0, 2.0 * 6 + 4)) == sgmgrasp.MASK_BIN
    assert checked > 0
    assert script.blocker_of(s, None) == 'none'


def test_tiny_run_prints_both_tables_and_writes_json(tmp_path, capsys):
    summary = load_benchmark('scene_experiments').main(['--steps', '2', '--train-samples', '4', '--test-scenes', '3',
                              '--workers', '0', '--out', str(tmp_path)])
    printed = capsys.readouterr().out
    assert '== carrier' in printed and '== clutter' in printed and 'paper:' in printed
    saved = json.loads((tmp_path / 'scene_experiments.json').read_text())
    carrier = saved['carrier']['results']
    assert set(carrier) == {'A (plain)', 'B (bin)'}
    # Both models are scored on the same scenes, which the wall distance puts in a group.
    totals = [{group: r['total'] for group, r in groups.items()} for groups in carrier.values()]
    assert totals[0] == totals[1] and sum(totals[0].values()) == 3 and set(totals[0]) <= {'near', 'centre'}
    assert 'centred on a wall' in printed and 'fingers meet another object' in printed
    assert (tmp_path / 'carrier_A.pt').exists() and (tmp_path / 'clutter_D.pt').exists()
    clutter = saved['clutter']['results']
    assert set(clutter) == {'C (single)', 'D (mixed)'}
    assert [set(r) for r in clutter.values()] == [{'all'}] * 2 and all(r['all']['total'] == 3 for r in clutter.values())
    assert (tmp_path / 'carrier.png').stat().st_size > 0 and (tmp_path / 'clutter.png').stat().st_size > 0
    assert tuple(summary['clutter']['sizes']) == (4, 2, 3)   # D: half of its 4 images single
    with pytest.raises(SystemExit, match="steps"):
        load_benchmark('scene_experiments').main(['--steps', '0'])


def test_score_counts_every_scene_once_for_each_model_in_its_group():
    # A model answering with each scene's own target maps scores what its labels score and
    # detects where their smoothed quality peaks; one answering with zeros detects nothing.
    script = load_benchmark('scene_experiments')
    dataset = RcStreamDataset(5, split='test', objects=(1, 2), crop=96, length=6, config=SMALL_CONFIG)
    scenes = [dataset.get_with_sample(index) for index in range(6)]
    items = [item for item, _ in scenes]
    detectable = sum(bool(detect_grasps(*post_process_output(*(item[key][0] for key in TARGET_MAPS))))
                     for item in items)
    groups = [len(sample.objects) for _, sample in scenes]
    seen = []

    def measure(sample, detection, success):
        seen.append((sample.seed, detection))
        return {'group': len(sample.objects), 'detected': detection is not None, 'succeeded': success}

    oracle_model = OracleModel(items)
    results, kept = script.score({'oracle': oracle_model, 'blind': OracleModel([])}, dataset, 6, measure)
    expected = {group: groups.count(group) for group in set(groups)}
    assert {group: r['total'] for group, r in results['oracle'].items()} == expected
    assert {group: r['total'] for group, r in results['blind'].items()} == expected
    oracle = {key: sum(r[key] for r in results['oracle'].values()) for key in ('correct', 'succeeded', 'detected')}
    assert oracle == {'correct': target_ceiling(items, (0,))[0], 'succeeded': oracle['correct'], 'detected': detectable}
    assert oracle['correct'] > 0, "the check needs a scene whose labels score"
    assert all(r['correct'] == r['detected'] == r['succeeded'] == 0 for r in results['blind'].values())
    assert len(seen) == 12 and [seed for seed, _ in seen[::2]] == [sample.seed for _, sample in scenes]
    for item, (_, detection), (_, nothing) in zip(items, seen[::2], seen[1::2]):
        # measure gets the detection in image pixels: the crop's, moved by the crop offset
        row, col, angle, length, _ = script.predict(oracle_model, item)
        top, left = item['crop_offset'].tolist()
        assert detection == (row + top, col + left, angle, length) and nothing is None
    assert [entry['index'] for entry in kept] == list(range(6))

