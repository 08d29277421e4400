"""Seeds and family splits: which native seed each dataset item gets, and which object
families each evaluation run holds out.

``sample_seed(seed, split, i, epoch, attempt)`` is the first 8 bytes (little endian) of
``blake2b(pack('<5Q', seed, split_tag, epoch, i, attempt), digest_size=8,
person=b'sgmgrasp.sample')`` with split_tag 0 for 'train' and 1 for 'test': distinct hash inputs,
so test samples live in a seed space disjoint from training.
"""

import hashlib
import struct

SPLIT_TAGS = {'train': 0, 'test': 1}
NUM_TEST_FAMILIES = 10
UINT64_MAX = (1 << 64) - 1


def hash64(person, *words):
    """First 8 bytes (little endian) of blake2b over the little-endian uint64 words."""
    for word in words:
        if not 0 <= word <= UINT64_MAX:
            raise ValueError(f"hash input {word} must lie in [0, 2**64)")
    digest = hashlib.blake2b(struct.pack(f'<{len(words)}Q', *words), digest_size=8,
                             person=person).digest()
    return int.from_bytes(digest, 'little')


def sample_seed(seed, split, index, epoch=0, attempt=0, views_per_scene=1):
    """Native seed of sample ``index`` (the hash in the module docstring).

    With ``views_per_scene = V`` the native library derives the scene from
    ``native_seed // V`` and the viewpoint from ``native_seed % V``; consecutive
    indices ``V*k .. V*k + V-1`` therefore get seeds with the same quotient (one
    dropped scene, V viewpoints): the hash is taken of ``index // V``.
    """
    if split not in SPLIT_TAGS:
        raise ValueError(f"split must be one of {sorted(SPLIT_TAGS)}, got {split!r}")
    scene = hash64(b'sgmgrasp.sample', seed, SPLIT_TAGS[split], epoch, index // views_per_scene, attempt)
    return (scene // views_per_scene) * views_per_scene + index % views_per_scene


def family_split(run=0):
    """(train_ids, test_ids) for evaluation run ``run``: 10 held-out of the 49 shape families.

    The random objects (``sgmgrasp.RANDOM_FAMILY``) are in neither list: they are a source of
    training objects (``RcStreamDataset(sources=...)``), never held out.

    Held-out families are picked round-robin over the categories (``sgmgrasp.family_categories``)
    so the test set covers as many categories as possible, like the paper's Table II; within a
    category, and for the category order, a blake2b hash of (run, id) decides. Run 0 is the
    default held-out set of ``RcStreamDataset``.
    """
    import sgmgrasp
    if run < 0:
        raise ValueError(f"run must be >= 0, got {run}")
    categories = sgmgrasp.family_categories()[:sgmgrasp.SHAPE_FAMILY_COUNT]
    by_category = {}
    for family, category in enumerate(categories):
        by_category.setdefault(category, []).append(family)
    rank = {family: hash64(b'sgmgrasp.split', run, family) for family in range(len(categories))}
    queues = [sorted(members, key=rank.get) for members in by_category.values()]
    queues.sort(key=lambda members: rank[members[0]])
    test = []
    while len(test) < min(NUM_TEST_FAMILIES, len(categories)):
        for queue in queues:
            if queue and len(test) < NUM_TEST_FAMILIES:
                test.append(queue.pop(0))
    test = sorted(test)
    train = [family for family in range(len(categories)) if family not in test]
    return train, test
