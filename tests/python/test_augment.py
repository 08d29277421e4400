import numpy as np
import pytest
import torch

from torch_data.augment import dihedral, random_dihedral
from torch_data.targets import draw_targets, grasp_to_rectangle

SIZE = 48


def _rectangles():
    # Overlapping rectangles at angles that are not multiples of 45 degrees, so a sign error in
    # cos 2θ or sin 2θ shows.
    return [grasp_to_rectangle(20, 18, 0.3, 24, 10), grasp_to_rectangle(28, 30, -1.1, 18, 8),
            grasp_to_rectangle(14, 34, 1.4, 14, 6)]


def _transform_points(points, turns, mirror):
    """Where pixel (row, col) goes under ``dihedral``: a left-right mirror, then quarter turns
    as ``torch.rot90`` (new[i, j] = old[j, S-1-i], so (r, c) -> (S-1-c, r))."""
    points = np.array(points, dtype=np.float64)
    if mirror:
        points[:, 1] = SIZE - 1 - points[:, 1]
    for _ in range(turns % 4):
        points = np.stack([SIZE - 1 - points[:, 1], points[:, 0]], axis=1)
    return points


@pytest.mark.parametrize('turns', range(4))
@pytest.mark.parametrize('mirror', [False, True])
def test_each_symmetry_maps_the_targets_onto_those_of_the_transformed_rectangles(turns, mirror):
    rects = _rectangles()
    maps = [torch.from_numpy(m)[None, None] for m in draw_targets(rects, (SIZE, SIZE))]
    x = torch.arange(SIZE * SIZE, dtype=torch.float32).view(1, 1, SIZE, SIZE)
    moved_x, moved = dihedral(x, maps, torch.tensor([turns]), torch.tensor([mirror]))
    expected = draw_targets([_transform_points(r, turns, mirror) for r in rects], (SIZE, SIZE))
    # The depth moves like the pixels: pixel (r, c) lands where _transform_points sends it.
    r, c = 5, 11
    (nr, nc), = _transform_points([[r, c]], turns, mirror).astype(int)
    assert moved_x[0, 0, nr, nc] == x[0, 0, r, c]
    pos, expected_pos = moved[0][0, 0].numpy(), expected[0]
    both = (pos > 0) & (expected_pos > 0)
    # The rasteriser's boundary rule is not symmetric, so edge pixels may differ; the labelled
    # regions must agree almost everywhere and the geometry must agree where both are labelled.
    assert both.sum() >= 0.9 * max((pos > 0).sum(), (expected_pos > 0).sum())
    for ours, theirs in zip(moved[1:], expected[1:]):
        np.testing.assert_allclose(ours[0, 0].numpy()[both], theirs[both], atol=1e-5)
    # Off the labels the maps keep GG-CNN's background constants (cos 1, sin 0, width 0).
    off = pos == 0
    assert (moved[1][0, 0].numpy()[off] == 1).all() and (moved[2][0, 0].numpy()[off] == 0).all()


def test_random_symmetries_come_from_the_generator_and_cover_all_eight():
    x = torch.rand(64, 1, SIZE, SIZE)
    maps = [torch.rand(64, 1, SIZE, SIZE) for _ in range(4)]
    first = random_dihedral(x, maps, torch.Generator().manual_seed(3))
    again = random_dihedral(x, maps, torch.Generator().manual_seed(3))
    torch.testing.assert_close(first[0], again[0], rtol=0, atol=0)
    seen = set()
    for i in range(64):
        for turns in range(4):
            for mirror in (False, True):
                candidate, _ = dihedral(x[i:i + 1], [m[i:i + 1] for m in maps],
                                        torch.tensor([turns]), torch.tensor([mirror]))
                if torch.equal(candidate, first[0][i:i + 1]):
                    seen.add((turns, mirror))
    assert len(seen) == 8


def test_dihedral_rejects_non_square_crops():
    with pytest.raises(ValueError, match='square'):
        dihedral(torch.zeros(1, 1, 4, 6), [torch.zeros(1, 1, 4, 6)] * 4,
                 torch.tensor([1]), torch.tensor([False]))
