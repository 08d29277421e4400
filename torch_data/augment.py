"""The eight symmetries of a square crop (rotations by k x 90 degrees, each also mirrored), applied
to a GG-CNN batch and its target maps together.

GG-CNN's Cornell loader rotates every training crop by a random k x 90 degrees
(``grasp_data.py``); the mirror images double that. A symmetry maps a labelled grasp onto the
labelled grasp of the transformed crop, so the target maps transform with the depth: positions
move with the pixels, the opening (width) is unchanged, and the grasp angle θ becomes θ + 90°
(cos 2θ and sin 2θ change sign) under a quarter turn and -θ (sin 2θ changes sign) under a
mirror; the background keeps GG-CNN's constants. The paper trains without augmentation
(section IV-A); ``torch_data.recipes`` says which recipe uses it.
"""

import torch


def dihedral(x, targets, rotations, mirrors):
    """Each sample ``i`` of ``x`` (N, C, H, W, square) and of the four target maps ``(pos, cos,
    sin, width)``, mirrored left-right when ``mirrors[i]`` and then turned ``rotations[i]``
    quarter turns (``torch.rot90``)."""
    if x.shape[-1] != x.shape[-2]:
        raise ValueError(f"dihedral augmentation needs square crops, got {tuple(x.shape[-2:])}")
    pos, cos, sin, width = targets
    out = [x.clone(), pos.clone(), cos.clone(), sin.clone(), width.clone()]
    for i, (turns, mirror) in enumerate(zip(rotations.tolist(), mirrors.tolist())):
        maps = [tensor[i] for tensor in (x, pos, cos, sin, width)]
        sign_cos, sign_sin = 1.0, 1.0
        if mirror:
            maps = [m.flip(-1) for m in maps]
            sign_sin = -sign_sin
        if turns % 4:
            maps = [torch.rot90(m, turns, (-2, -1)) for m in maps]
        if turns % 2:
            sign_cos, sign_sin = -sign_cos, -sign_sin
        # Only the labelled pixels carry a grasp angle: the background keeps GG-CNN's cos 1,
        # sin 0, as if the maps were drawn from the transformed rectangles.
        labelled = maps[1] > 0
        maps[2] = torch.where(labelled, maps[2] * sign_cos, maps[2])
        maps[3] = torch.where(labelled, maps[3] * sign_sin, maps[3])
        for tensor, m in zip(out, maps):
            tensor[i] = m
    return out[0], tuple(out[1:])


def random_dihedral(x, targets, generator):
    """``dihedral`` with a symmetry drawn per sample from ``generator`` (a torch.Generator)."""
    rotations = torch.randint(4, (x.shape[0],), generator=generator)
    mirrors = torch.randint(2, (x.shape[0],), generator=generator).bool()
    return dihedral(x, targets, rotations, mirrors)
