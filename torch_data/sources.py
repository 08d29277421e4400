"""Where a stream's objects come from: the native configuration of ``RcStreamDataset``'s
``sources`` and ``mesh_dirs`` options.

``sources`` maps each of ``'families'`` (the split's shape families), ``'random'`` (random
objects, unions of random convex pieces: ``sgmgrasp.RANDOM_FAMILY``) and ``'meshes'`` (the
files of ``mesh_dirs``) to a non-negative weight; each object of a scene draws its source with
these relative weights (the native ``SGG_OBJECTS_MIXED``). ``None``, or families alone, is the
plain stream of the split's families, byte for byte. Random objects are for training: the
test split refuses them, so held-out figures stay on held-out families (or the user's meshes).
"""

import os

SOURCE_NAMES = ('families', 'random', 'meshes')


def parse_sources(sources, split):
    """Validated ``{name: weight}`` (all three names) or None for families only."""
    if sources is None:
        return None
    if not isinstance(sources, dict) or not sources:
        raise ValueError(f"sources must be a dict of weights over {SOURCE_NAMES}, got {sources!r}")
    unknown = sorted(set(sources) - set(SOURCE_NAMES))
    if unknown:
        raise ValueError(f"sources: unknown source {unknown[0]!r}; the sources are {SOURCE_NAMES}")
    weights = {name: float(sources.get(name, 0.0)) for name in SOURCE_NAMES}
    for name, weight in weights.items():
        if not 0.0 <= weight <= 1e6:
            raise ValueError(f"sources[{name!r}] = {weight} must lie in [0, 1e6]")
    if sum(weights.values()) <= 0:
        raise ValueError(f"sources: at least one weight must be positive, got {sources!r}")
    if split == 'test' and weights['random'] > 0:
        raise ValueError("sources['random'] > 0 on the test split: random objects are a training "
                         "source; held-out scenes draw held-out families or your meshes")
    return weights


def mesh_folders(mesh_dirs):
    """A folder or a list of folders, as a list of strings."""
    if mesh_dirs is None:
        return []
    folders = [mesh_dirs] if isinstance(mesh_dirs, (str, os.PathLike)) else list(mesh_dirs)
    folders = [os.fspath(folder) for folder in folders]
    for folder in folders:
        if ':' in folder:
            raise ValueError(f"mesh_dirs: {folder!r} contains ':', which separates folders natively")
    return folders


def sources_config(weights, folders):
    """The native config keys for validated ``weights`` and ``folders``."""
    if weights is None:
        if folders:
            raise ValueError("mesh_dirs needs sources with a 'meshes' weight > 0")
        return {}
    if weights['meshes'] > 0 and not folders:
        raise ValueError("sources['meshes'] > 0 needs mesh_dirs (a folder or a list of folders)")
    if folders and weights['meshes'] == 0:
        raise ValueError("mesh_dirs is given but sources['meshes'] is 0")
    if weights['random'] == 0 and weights['meshes'] == 0:
        return {}   # families only: the plain stream, whose bytes the mixed draw would change
    config = {'object_source': 'mixed', 'source_weight_families': weights['families'],
              'source_weight_random': weights['random'], 'source_weight_meshes': weights['meshes']}
    if folders:
        config['mesh_dir'] = ':'.join(folders)
    return config
