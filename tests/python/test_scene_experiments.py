"""benchmarks/scene_experiments.py end to end at a tiny size, and its geometry measures
(wall distance, what a predicted rectangle's fingers meet) on generated bin scenes."""
import json

import numpy as np
import pytest
import torch

import sgmgrasp
from conftest import load_benchmark

torch.set_num_threads(1)
SMALL = {'width': 160, 'height': 120, 'focal_px': 136.0, 'cx': 79.5, 'cy': 59.5, 'matcher': 'none'}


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
    for groups in carrier.values():
        assert sum(r['total'] for r in groups.values()) == 3
        assert set(groups) <= {'near', 'centre'}
        assert all(0 <= r['wall_hits'] <= r['detected'] <= r['total'] and 0 <= r['on_wall'] <= r['total']
                   for r in groups.values())
    assert 'centred on a wall' in printed and 'fingers meet another object' in printed
    assert (tmp_path / 'carrier_A.pt').exists() and (tmp_path / 'clutter_D.pt').exists()
    clutter = saved['clutter']['results']
    assert set(clutter) == {'C (single)', 'D (mixed)'}
    assert all(r['all']['total'] == 3 and 0 <= r['all']['collisions'] <= r['all']['detected']
               for r in clutter.values())
    assert (tmp_path / 'carrier.png').stat().st_size > 0 and (tmp_path / 'clutter.png').stat().st_size > 0
    assert tuple(summary['clutter']['sizes']) == (4, 2, 3)   # D: half of its 4 images single
    with pytest.raises(SystemExit, match="steps"):
        load_benchmark('scene_experiments').main(['--steps', '0'])
