import json
import math
import os

import numpy as np
import pytest
import torch
from PIL import Image

from conftest import TINY_CONFIG, OracleModel, load_benchmark
from torch_data.evaluation import evaluate_held_out, evaluate_iou
from torch_data.folders import (CornellDataset, JacquardDataset, collate_grasps,
                                load_cornell_rectangles, open_folder)
from torch_data.models import GGCNN, count_parameters
from torch_data.targets import (TARGET_MAPS, draw_targets, grasp_to_rectangle, normalise_depth,
                                rectangle_angle, rectangle_length)
from torch_data.cache import make_loader
from torch_data.train import train

# The shared CPUs are oversubscribed; intra-op threads then spin instead of helping.
torch.set_num_threads(1)
SIZE = 96
SMALL_NATIVE = TINY_CONFIG


def synthetic_samples(count, seed=0, size=SIZE):
    """Boxes on a plane with one grasp across each box: GG-CNN items without the binding."""
    rng = np.random.default_rng(seed)
    items = []
    for index in range(count):
        depth = np.full((size, size), 0.8, dtype=np.float32)
        row, col = rng.integers(size // 3, size - size // 3, size=2)
        angle = rng.uniform(-1.5, 1.5)
        depth[row - size // 12:row + size // 12, col - size // 12:col + size // 12] = 0.7
        rect = grasp_to_rectangle(row, col, angle, size * 3 // 8, size * 3 // 16)
        maps = draw_targets([rect], (size, size))
        item = {'x': torch.from_numpy(normalise_depth(depth)[None])}
        item.update({k: torch.from_numpy(m[None]) for k, m in
                     zip(('pos', 'cos', 'sin', 'width'), maps)})
        item.update(grasps=torch.from_numpy(rect[None].astype(np.float32)),
                    num_grasps=torch.tensor(1), index=torch.tensor(index))
        items.append(item)
    return items


def test_ggcnn_overfits_eight_samples():
    torch.manual_seed(0)
    batch = collate_grasps(synthetic_samples(8, size=48))
    model = GGCNN()
    optimiser = torch.optim.Adam(model.parameters(), lr=3e-3)
    targets = [batch[k] for k in ('pos', 'cos', 'sin', 'width')]
    first = None
    for _ in range(300):
        loss = model.compute_loss(batch['x'], targets)['loss']
        first = first if first is not None else loss.item()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        if loss.item() < first / 10:
            break
    assert loss.item() < first / 10


def test_train_loop_on_a_map_dataset_writes_checkpoints(tmp_path):
    torch.manual_seed(0)
    samples = synthetic_samples(4)
    loader = make_loader(samples, batch_size=2, workers=0, shuffle=True)
    result = train(GGCNN(), loader, make_loader(samples[:2], 2, 0), epochs=3,
                   batches_per_epoch=2, steps=5, out_dir=str(tmp_path), progress=False)
    history = result['history']
    assert [entry['steps'] for entry in history] == [2, 4, 5]
    assert all(entry['total'] == 2 for entry in history)
    assert result['samples'] == 10 and result['samples_per_second'] > 0
    # weights per completed epoch (none is picked on the held-out set) and the run's
    # checkpoint after its last step
    assert sorted(p.name for p in tmp_path.glob('*.pt')) == ['checkpoint.pt',
                                                             'epoch_00_statedict.pt',
                                                             'epoch_01_statedict.pt']
    assert torch.load(tmp_path / 'checkpoint.pt', weights_only=False)['step'] == 5
    assert result['final']['correct'] == history[-1]['correct']


def test_a_run_without_steps_is_a_clear_error():
    samples = synthetic_samples(2)
    with pytest.raises(ValueError, match='at least one step, got steps=0'):
        train(GGCNN(), make_loader(samples, 2, 0), make_loader(samples, 2, 0), steps=0,
              progress=False)


def test_augmented_cosine_training_is_reproducible_from_its_seed():
    samples = synthetic_samples(4)

    def weights(seed):
        torch.manual_seed(0)
        model = GGCNN()
        train(model, make_loader(samples, 2, 0, shuffle=True), make_loader(samples[:2], 2, 0),
              epochs=1, batches_per_epoch=3, progress=False, augment=True,
              lr_schedule='cosine', seed=seed)
        return torch.cat([p.detach().flatten() for p in model.parameters()])

    first = weights(1)
    torch.testing.assert_close(weights(1), first, rtol=0, atol=0)
    # another seed draws other symmetries, so the weights differ
    assert not torch.equal(weights(2), first)
    with pytest.raises(ValueError, match='lr_schedule'):
        train(GGCNN(), make_loader(samples, 2, 0), make_loader(samples[:2], 2, 0), epochs=1,
              batches_per_epoch=1, progress=False, lr_schedule='step')


def test_perfect_predictions_score_full_iou_success():
    Oracle = OracleModel
    samples = synthetic_samples(6)
    assert evaluate_iou(Oracle(samples), make_loader(samples, 3, 0)) == (6, 6)
    result = evaluate_held_out(Oracle(samples), make_loader(samples, 3, 0))
    assert (result['correct'], result['total'], result['detected']) == (6, 6, 6)
    assert result['angle_error_deg'] < 5 and 0.8 < result['opening_ratio'] < 1.25
    assert evaluate_iou(Oracle(samples), make_loader(samples, 4, 0), max_samples=5) == (5, 5)


def write_tiff(path, array):
    Image.fromarray(array.astype(np.float32), mode='F').save(path)


def write_cornell_folder(root, images=1):
    (root / '01').mkdir(parents=True)
    depth = np.full((120, 160), 0.6, dtype=np.float32)
    depth[50:70, 80:100] = 0.5
    lines = ["80.4 50.6", "110.2 50.6", "110.2 65.5", "80.4 65.5",     # x y per corner
             "NaN 10", "20 10", "20 20", "10 20",                       # skipped like GG-CNN
             "90 40", "90 80", "100 80", "100 40"]
    for image in range(images):
        write_tiff(root / '01' / f'pcd{100 + image:04d}d.tiff', depth)
        (root / '01' / f'pcd{100 + image:04d}cpos.txt').write_text("\n".join(lines) + "\n")
    return depth


def test_cornell_folder_reader(tmp_path):
    depth = write_cornell_folder(tmp_path)
    rects = load_cornell_rectangles(tmp_path / '01' / 'pcd0100cpos.txt')
    np.testing.assert_array_equal(rects, [[[51, 80], [51, 110], [66, 110], [66, 80]],
                                          [[40, 90], [80, 90], [80, 100], [40, 100]]])
    dataset = open_folder(str(tmp_path), 'cornell', output_size=SIZE)
    assert isinstance(dataset, CornellDataset) and len(dataset) == 1
    item = dataset[0]
    # crop centred on the integer mean corner (59, 95) -> top 11, left 47 (inside 120x160)
    assert item['crop_offset'].tolist() == [11, 47]
    np.testing.assert_array_equal(item['grasps'].numpy(), rects - [11, 47])
    np.testing.assert_allclose(item['x'][0].numpy(),
                               normalise_depth(depth[11:11 + SIZE, 47:47 + SIZE]))
    expected = draw_targets(rects - [11, 47], (SIZE, SIZE))
    np.testing.assert_array_equal(item['pos'][0].numpy(), expected[0])
    with pytest.raises(FileNotFoundError, match="sub-folders"):
        CornellDataset(str(tmp_path / '01'))


def test_jacquard_folder_reader(tmp_path):
    (tmp_path / 'obj').mkdir()
    write_tiff(tmp_path / 'obj' / '0_obj_perfect_depth.tiff', np.full((192, 192), 1.2))
    (tmp_path / 'obj' / '0_obj_grasps.txt').write_text("96;48;30;40;10\n100;100;-90;60;20\n")
    dataset = open_folder(str(tmp_path), 'jacquard', output_size=SIZE)
    assert isinstance(dataset, JacquardDataset)
    item = dataset[0]
    assert item['x'].shape == (1, SIZE, SIZE) and torch.all(item['x'] == 0)
    rects = item['grasps'].numpy().astype(np.float64)
    assert int(item['num_grasps']) == 2
    expected = np.trunc(grasp_to_rectangle(48, 96, -math.pi / 6, 40, 10) * 0.5)
    np.testing.assert_array_equal(rects[0], expected)
    assert rectangle_angle(rects[0]) == pytest.approx(-math.pi / 6, abs=0.1)   # theta flipped
    assert rectangle_length(rects[0]) == pytest.approx(20, abs=1.5)             # opening * 0.5
    batch = collate_grasps([item, dataset[0]])
    assert batch['grasps'].shape == (2, 2, 4, 2)
    with pytest.raises(ValueError, match="format"):
        open_folder(str(tmp_path), 'graspnet')


def test_train_cli_short_run(tmp_path, capsys):
    from torch_data.train import main
    out = tmp_path / 'run'
    main(['--steps', '3', '--batches-per-epoch', '2', '--batch-size', '2', '--crop', str(SIZE),
          '--val-samples', '2', '--cache', '4', '--workers', '1', '--no-progress', '--out', str(out),
          '--config', json.dumps(SMALL_NATIVE)])
    printed = capsys.readouterr().out
    assert 'samples/s' in printed and 'final held-out IoU success' in printed
    # --no-progress hides the bars only: every validation's held-out figure is still printed.
    assert 'step 2: loss' in printed and 'step 3: loss' in printed
    history = json.loads((out / 'history.json').read_text())['history']
    assert [entry['steps'] for entry in history] == [2, 3]
    assert (out / 'curves.png').stat().st_size > 0 and (out / 'final_statedict.pt').exists()


def test_train_cli_trains_and_scores_an_rgbd_ggcnn(tmp_path, capsys):
    from torch_data.train import build_parser, main, resolve_recipe
    recipe = resolve_recipe(build_parser().parse_args(['--inputs', 'rgbd']))
    assert recipe.stream_options()['inputs'] == 'rgbd'
    assert recipe.model().conv1.in_channels == 4
    out = tmp_path / 'run'
    main(['--steps', '2', '--batches-per-epoch', '2', '--batch-size', '2', '--crop', str(SIZE),
          '--val-samples', '2', '--cache', '4', '--workers', '0', '--no-progress', '--out', str(out),
          '--inputs', 'rgbd', '--config', json.dumps(SMALL_NATIVE)])
    assert 'final held-out IoU success' in capsys.readouterr().out
    state = torch.load(out / 'final_statedict.pt', weights_only=True)
    assert state['conv1.weight'].shape[1] == 4
    with pytest.raises(SystemExit):
        build_parser().parse_args(['--inputs', 'ir'])


def test_iou_benchmark_cross_evaluates_folders(tmp_path, capsys):
    from torch_data import iou_benchmark as benchmark
    write_cornell_folder(tmp_path / 'cornell', images=3)
    results = benchmark.main(['--train-dir', str(tmp_path / 'cornell'), '--test-dir',
                              str(tmp_path / 'cornell'), '--format', 'cornell', '--crop',
                              str(SIZE), '--batches-per-epoch', '2', '--batch-size', '2',
                              '--workers', '0', '--val-samples', '2', '--no-progress',
                              '--out', str(tmp_path / 'out')])
    assert len(results) == 1 and results[0]['total'] == 3
    assert 'correctly predicted grasps' in capsys.readouterr().out
    saved = json.loads((tmp_path / 'out' / 'results.json').read_text())
    assert saved['runs'][0]['total'] == 3
    # The model after the last step, saved as the last epoch's checkpoint and scored again
    # through --load, gets the count the training run reported.
    run_dir = tmp_path / 'out' / f"{results[0]['recipe']}_run1"
    last = sorted(run_dir.glob('epoch_*_statedict.pt'))[-1]
    reloaded = benchmark.main(['--load', str(last), '--test-dir', str(tmp_path / 'cornell'),
                               '--format', 'cornell', '--crop', str(SIZE), '--workers', '0',
                               '--no-progress', '--out', str(tmp_path / 'reloaded')])
    assert (reloaded[0]['correct'], reloaded[0]['total']) == (results[0]['correct'], 3)
    # The training run drew its held-out curve; the --load run has none, so it writes no
    # empty figure and says so.
    assert results[0]['curve'] and (tmp_path / 'out' / 'curves.png').stat().st_size > 0
    assert not (tmp_path / 'reloaded' / 'curves.png').exists()
    assert 'curves.png not written' in capsys.readouterr().out


def test_benchmark_script_is_the_module():
    """benchmarks/iou_benchmark.py is a thin script over torch_data.iou_benchmark: run from
    another folder it gives the module's --help, without any sys.path set-up of its own."""
    import subprocess
    import sys
    script = os.path.join(os.path.dirname(__file__), '..', '..', 'benchmarks', 'iou_benchmark.py')
    env = {k: v for k, v in os.environ.items() if k != 'PYTHONPATH'}
    outputs = [subprocess.run([sys.executable, *form, '--help'], capture_output=True, text=True,
                              check=True, cwd='/', env=env, timeout=300).stdout
               for form in ([os.path.abspath(script)], ['-m', 'torch_data.iou_benchmark'])]
    assert '--recipes' in outputs[0] and outputs[0] == outputs[1]


def test_cornell_lines_round_trip_through_the_reader(tmp_path):
    from torch_data.export import cornell_lines
    grasps = np.zeros(2, dtype=[('center_x', '<f4'), ('center_y', '<f4'), ('angle', '<f4'),
                                ('opening', '<f4'), ('jaw', '<f4')])
    grasps[0] = (40.5, 30.25, 0.7, 33.3, 11.0)
    grasps[1] = (12.0, 50.0, -1.2, 20.0, 8.5)
    path = tmp_path / 'pcd0000cpos.txt'
    path.write_text("\n".join(cornell_lines(grasps)) + "\n")
    expected = [np.round(grasp_to_rectangle(float(g['center_y']), float(g['center_x']),
                                            float(g['angle']), float(g['opening']),
                                            float(g['jaw']))) for g in grasps]
    np.testing.assert_array_equal(load_cornell_rectangles(path), expected)


@pytest.mark.parametrize("flag,value", [('--steps', '0'), ('--epochs', '0'), ('--workers', '-1'),
                                        ('--batch-size', '0')])
def test_train_cli_rejects_bad_sizes(flag, value):
    from torch_data.train import main
    with pytest.raises(SystemExit, match=flag):
        main([flag, value])


def test_short_training_on_a_small_fixed_stream_detects_grasps():
    """The CPU recipe's loss crosses GG-CNN's detection threshold within a short training on
    16 generated samples and gets grasps right on them: a recipe whose quality map can never
    reach 0.2 fails here. 300 steps: with the recipe's own training labels (best last, graded
    quality) 100 steps got none right and 300 got 4 of 16."""
    from torch_data.dataset import RcStreamDataset
    from torch_data.recipes import RECIPES
    from torch_data.cache import CachedSamples
    recipe = RECIPES['cpu']
    stream = RcStreamDataset(5, split='train', crop=SIZE, config=recipe.native_config(),
                             **recipe.stream_options())
    samples = CachedSamples(stream, 16, workers=0, progress=False)
    torch.manual_seed(0)
    model = GGCNN()
    result = train(model, make_loader(samples, 8, 0, shuffle=True), make_loader(samples, 16, 0),
                   epochs=1, batches_per_epoch=300, progress=False,
                   **recipe.training_options())
    final = result['final']
    assert final['total'] == 16
    assert final['q_max_positive'] > 0.2
    assert final['correct'] > 0, final


def test_cached_samples_give_back_the_stream_items_bit_for_bit():
    from torch_data.dataset import RcStreamDataset
    from torch_data.cache import CachedSamples
    stream = RcStreamDataset(3, split='train', crop=SIZE, config=SMALL_NATIVE, best_last=True)
    cached = CachedSamples(stream, 6, workers=1, progress=False)
    assert len(cached) == 6
    for index in range(6):
        expected = stream.get(index)
        item = cached[index]
        for key in CachedSamples.KEYS + ('pos', 'cos', 'sin', 'width'):
            assert torch.equal(item[key], expected[key]), key
    labelled = [int(cached.items[i]['labelled'].numel()) for i in range(6)]
    assert sum(labelled) > 0
    with pytest.raises(ValueError, match="target maps"):
        bad = dict(expected, cos=torch.zeros_like(expected['cos']))
        CachedSamples._pack(bad)
    graded = RcStreamDataset(3, split='train', crop=SIZE, config=SMALL_NATIVE, best_last=True,
                             quality_floor=0.5)
    cached = CachedSamples(graded, 6, workers=0, progress=False)
    values = torch.cat([cached[i]['pos'].flatten() for i in range(6)])
    assert ((values > 0) & (values < 1)).any()
    for index in range(6):
        for key in CachedSamples.KEYS + ('pos', 'cos', 'sin', 'width'):
            assert torch.equal(cached[index][key], graded.get(index)[key]), key


def test_train_cli_options_override_the_recipe():
    from torch_data.train import build_parser, resolve_recipe
    parser = build_parser()
    default = resolve_recipe(parser.parse_args([]))
    assert default.name == 'cpu' and default.augment and default.balance_crops
    changed = resolve_recipe(parser.parse_args(['--no-augment', '--no-balance-crops',
                                                '--width-weight', '1', '--lr-schedule',
                                                'constant']))
    assert changed.training_options() == {**default.training_options(), 'augment': False,
                                          'balance_crops': False, 'width_weight': 1.0,
                                          'lr_schedule': 'constant'}
    assert resolve_recipe(parser.parse_args(['--quality-floor', '0.75'])).stream_options() == \
        {**default.stream_options(), 'quality_floor': 0.75}
    with pytest.raises(SystemExit, match="quality-floor"):
        resolve_recipe(parser.parse_args(['--quality-floor', '0']))
    # The paper's recipe changes nothing: its options are the training loop's and the
    # dataset's own defaults (GG-CNN's loss and Adam 1e-3; GG-CNN's target maps).
    import inspect
    from torch_data.dataset import RcStreamDataset
    paper = resolve_recipe(parser.parse_args(['--recipe', 'paper']))
    for options, function in ((paper.training_options(), train),
                              (paper.stream_options(), RcStreamDataset.__init__)):
        defaults = inspect.signature(function).parameters
        assert options == {name: defaults[name].default for name in options}
    mixed = resolve_recipe(parser.parse_args(['--random-fraction', '0.25']))
    assert mixed.stream_options()['sources'] == {'families': 0.75, 'random': 0.25}
    with pytest.raises(SystemExit, match="random-fraction"):
        resolve_recipe(parser.parse_args(['--random-fraction', '1.5']))
    zoomed = resolve_recipe(parser.parse_args(['--zoom', '0.8', '1.25']))
    assert zoomed.stream_options() == {**default.stream_options(), 'zoom': (0.8, 1.25)}
    # The dataset's checks, their messages naming the option.
    for flag, values, keyword, value in (('--zoom', ['1.25', '0.8'], 'zoom', (1.25, 0.8)),
                                         ('--zoom', ['0.5', '9'], 'zoom', (0.5, 9.0)),
                                         ('--quality-floor', ['0'], 'quality_floor', 0.0)):
        with pytest.raises(SystemExit) as cli:
            resolve_recipe(parser.parse_args([flag, *values]))
        with pytest.raises(ValueError) as dataset:
            RcStreamDataset(**{keyword: value})
        assert str(cli.value) == str(dataset.value).replace(keyword, flag, 1)
        assert str(cli.value).startswith(flag)


def test_training_fit_scores_own_crops_of_each_training_size(capsys):
    """benchmarks/training_fit.py trains once per size on the first N cached scenes and scores
    up to --own-samples of exactly those crops, evenly spaced, beside the held-out set."""
    fit = load_benchmark('training_fit')
    assert fit.evenly_spaced(10, 4) == [0, 2, 4, 6]
    assert fit.evenly_spaced(3, 200) == [0, 1, 2]
    results = fit.main(['--train-sizes', '2', '5', '--steps', '2', '--own-samples', '3',
                        '--test-samples', '2', '--workers', '0', '--no-progress'])
    assert [r['train_size'] for r in results] == [2, 5]
    assert [r['own']['total'] for r in results] == [2, 3]
    assert all(r['held_out']['total'] == 2 and r['steps'] == 2 for r in results)
    assert 'own crops' in capsys.readouterr().out
    with pytest.raises(SystemExit, match='--train-sizes'):
        fit.main(['--train-sizes', '0'])


def test_training_fit_variants_change_the_model_or_the_labels_alone():
    """--variants: 'wide' and 'uniform32' are GG-CNN's shape with other channel counts;
    'best-label' keeps the depth and grasps and redraws the target maps from the first
    (best-scored) rectangle alone, with quality 1."""
    fit = load_benchmark('training_fit')
    wide = GGCNN(filter_sizes=fit.VARIANTS['wide'][0])
    assert wide.conv1.out_channels == 64 and wide.convt3.out_channels == 64
    assert count_parameters(wide) > count_parameters(GGCNN())
    assert wide(torch.zeros(1, 1, 96, 96))[0].shape == (1, 1, 96, 96)
    with pytest.raises(ValueError, match='filter_sizes'):
        GGCNN(filter_sizes=(8, 8))

    # Two rectangles far apart; the best (first) one alone is drawn.
    best = grasp_to_rectangle(20, 20, 0.0, 12, 6)
    other = grasp_to_rectangle(70, 70, 0.5, 30, 6)
    maps = draw_targets([best, other], (96, 96), np.array([1.0, 0.5]))
    grasps = torch.zeros(4, 4, 2)
    grasps[0], grasps[1] = torch.from_numpy(best), torch.from_numpy(other)
    item = {'x': torch.ones(1, 96, 96), 'grasps': grasps, 'num_grasps': torch.tensor(2),
            'index': torch.tensor(7)}
    item.update({name: torch.from_numpy(m)[None] for name, m in zip(TARGET_MAPS, maps)})
    redrawn = fit.BestRectangleTargets([item])[0]
    assert redrawn['x'] is item['x'] and int(redrawn['index']) == 7
    assert float(redrawn['pos'][0, 20, 20]) == 1.0 and float(item['pos'][0, 70, 70]) == 0.5
    assert float(redrawn['pos'][0, 70, 70]) == 0.0  # the second rectangle is gone
    assert float(redrawn['width'][0, 20, 20]) == pytest.approx(12 / 150)
    assert int((redrawn['pos'] > 0).sum()) < int((item['pos'] > 0).sum())

    results = fit.main(['--train-sizes', '3', '--steps', '1', '--own-samples', '2',
                        '--test-samples', '2', '--workers', '0', '--no-progress',
                        '--variants', 'ggcnn', 'best-label'])
    assert [r['variant'] for r in results] == ['ggcnn', 'best-label']


def test_inputs_benchmark_trains_depth_and_rgbd_on_the_same_scenes(tmp_path, capsys):
    inputs = load_benchmark('inputs')
    record = inputs.main(['--steps', '2', '--eval-every', '1', '--val-samples', '2',
                          '--outside-scenes', '0', '--workers', '0', '--no-progress',
                          '--out', str(tmp_path / 'runs'), '--results', str(tmp_path / 'r.json'),
                          '--cache', '4', '--batch-size', '2', '--crop', str(SIZE),
                          '--config', json.dumps(SMALL_NATIVE)])
    assert [run['inputs'] for run in record['runs']] == ['depth', 'rgbd']
    assert all(run['held_out']['total'] == 2 and [p['steps'] for p in run['curve']] == [1, 2]
               for run in record['runs'])
    assert json.loads((tmp_path / 'r.json').read_text()) == record
    for name, channels in (('depth', 1), ('rgbd', 4)):
        state = torch.load(tmp_path / 'runs' / name / 'final_statedict.pt', weights_only=True)
        assert state['conv1.weight'].shape[1] == channels
    assert 'rgbd' in capsys.readouterr().out
