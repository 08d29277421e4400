"""Outside shapes: meshes from a public source that none of the generator's families made, to
score how a network trained on the stream grasps shapes it never saw.

The source is ``pybullet_data``, the data folder of the ``pybullet`` wheel (pinned in
requirements.txt; only its mesh files are read, pybullet itself is never imported):

* ``random_urdfs``: its 1000 randomly generated compound objects (``random_urdfs/NNN/NNN.obj``,
  made for learned grasping in simulation), scaled to 8 cm across;
* ``household``: its household objects and toys (duck, teddy, bunny, mug, ball, stone, lego
  brick, torus, domino, jenga block, shape-sorter pieces), scaled to 10 cm across.

Scenes hold one such object, in the recipe's sensor mode and crop, labelled at the paper's
density on the test split's seeds, and are scored with GG-CNN's rule (``torch_data.evaluation``).
The labels' own ceiling (their target maps fed through the same rule, sharp and blurred) says
how much of a shortfall is the network's.
"""

import os

from .cache import CachedSamples, make_loader
from .evaluation import evaluate_held_out, target_ceiling

OUTSIDE_SETS = {
    # 168 is left out: assimp finds no mesh in it ("corrupt or degenerate"), so the library
    # refuses it.
    'random_urdfs': {'size_m': 0.08,
                     'files': [f'random_urdfs/{i:03d}/{i:03d}.obj' for i in range(1000) if i != 168]},
    'household': {'size_m': 0.10,
                  'files': ['duck.obj', 'teddy2_VHACD_CHs.obj', 'bunny.obj', 'objects/mug.obj',
                            'soccerball.obj', 'sphere_smooth.obj', 'stone.obj', 'lego/lego.obj',
                            'torus/torus_textured.obj', 'domino/domino.obj', 'jenga/jenga.obj',
                            'toys/prism.obj', 'toys/concave_box.obj', 'toys/shape_sorter.obj']},
}
CEILING_BLUR_PX = 2.0   # the blurred ceiling's Gaussian sigma


def pybullet_data_path():
    try:
        import pybullet_data
    except ImportError as error:
        raise RuntimeError("the outside-shape sets need the pybullet wheel's data "
                           "(`make deps` installs requirements.txt)") from error
    return pybullet_data.getDataPath()


def mesh_folder(name, root):
    """A folder under ``root`` with links to set ``name``'s mesh files only (their own folders
    hold other files too); made once, idempotently."""
    if name not in OUTSIDE_SETS:
        raise ValueError(f"outside set must be one of {sorted(OUTSIDE_SETS)}, got {name!r}")
    data = pybullet_data_path()
    folder = os.path.join(root, name)
    os.makedirs(folder, exist_ok=True)
    for relative in OUTSIDE_SETS[name]['files']:
        link = os.path.join(folder, relative.replace('/', '_'))
        if not os.path.lexists(link):
            os.symlink(os.path.join(data, relative), link)
    return folder


def outside_dataset(name, recipe, seed, root, crop_mode='center'):
    """Held-out-style stream of one-object scenes of set ``name`` (see the module docstring)."""
    from .dataset import RcStreamDataset
    config = {**recipe.native_config(training=False), 'mesh_normalize_size': OUTSIDE_SETS[name]['size_m']}
    return RcStreamDataset(seed, split='test', objects=(1, 1), crop=recipe.crop, crop_mode=crop_mode,
                           sources={'meshes': 1.0}, mesh_dirs=mesh_folder(name, root), inputs=recipe.inputs,
                           config=config)


def score_scenes(model, dataset, scenes, workers=2, device='cpu', desc='scenes', progress=True):
    """{correct, total, iou_success, ceiling_sharp, ceiling_blurred, generation_s} of ``model``
    on ``scenes`` items of ``dataset``, generated once."""
    cached = CachedSamples(dataset, scenes, workers, desc, progress)
    scored = evaluate_held_out(model, make_loader(cached, 16, 0), device)
    ceiling = target_ceiling((cached[i] for i in range(len(cached))), (0, CEILING_BLUR_PX))
    return {'correct': scored['correct'], 'total': scored['total'], 'iou_success': scored['iou_success'],
            'ceiling_sharp': ceiling[0] / len(cached), 'ceiling_blurred': ceiling[CEILING_BLUR_PX] / len(cached),
            'generation_s': cached.seconds}


def score_outside(model, recipe, names, scenes, seed, root, workers=2, device='cpu',
                  progress=True):
    """{set: score_scenes(...)} of ``model`` on each outside set."""
    return {name: score_scenes(model, outside_dataset(name, recipe, seed, root), scenes, workers, device,
                               f'outside set {name}', progress)
            for name in names}


def format_outside(results):
    """One line per set: the model's success and the labels' ceiling, with the counts."""
    return [f"outside set {name}: IoU success {r['correct']}/{r['total']} = "
            f"{100 * r['iou_success']:.1f}% (labels' own maps: sharp {100 * r['ceiling_sharp']:.1f}%, "
            f"blurred sigma {CEILING_BLUR_PX:g} px {100 * r['ceiling_blurred']:.1f}%)"
            for name, r in results.items()]
