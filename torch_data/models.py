"""GG-CNN (Morrison, Corke, Leitner, RSS 2018), as dougsm/ggcnn ``models/ggcnn.py``."""

import torch
import torch.nn.functional as F
from torch import nn

from .targets import TARGET_MAPS

# (out channels, kernel, stride, padding) of the three encoder convolutions; the decoder mirrors
# them with transposed convolutions (output_padding 1), as in the reference implementation.
FILTER_SIZES = (32, 16, 8, 8, 16, 32)
_KERNEL_SIZES = (9, 5, 3, 3, 5, 9)
_STRIDES = (3, 2, 2, 2, 2, 3)


class GGCNN(nn.Module):
    """Generative Grasping CNN: depth (N, C, H, W) -> (pos, cos2θ, sin2θ, width) maps.

    62,420 parameters for one input channel. The output has the input's size when H and W are
    multiples of 12 (e.g. 300 -> 100 -> 50 -> 25 -> 50 -> 100 -> 301 -> 300 via the 2x2 heads).
    ``filter_sizes`` (six channel counts, encoder then decoder) replaces GG-CNN's
    (32, 16, 8, 8, 16, 32) for capacity experiments (``benchmarks/training_fit.py``); the
    kernels, strides and heads stay GG-CNN's.
    """

    def __init__(self, input_channels=1, filter_sizes=FILTER_SIZES):
        super().__init__()
        if len(filter_sizes) != len(FILTER_SIZES) or min(filter_sizes) < 1:
            raise ValueError(f"filter_sizes must be {len(FILTER_SIZES)} positive channel "
                             f"counts, got {filter_sizes!r}")
        f, k, s = tuple(int(n) for n in filter_sizes), _KERNEL_SIZES, _STRIDES
        self.conv1 = nn.Conv2d(input_channels, f[0], k[0], stride=s[0], padding=3)
        self.conv2 = nn.Conv2d(f[0], f[1], k[1], stride=s[1], padding=2)
        self.conv3 = nn.Conv2d(f[1], f[2], k[2], stride=s[2], padding=1)
        self.convt1 = nn.ConvTranspose2d(f[2], f[3], k[3], stride=s[3], padding=1,
                                         output_padding=1)
        self.convt2 = nn.ConvTranspose2d(f[3], f[4], k[4], stride=s[4], padding=2,
                                         output_padding=1)
        self.convt3 = nn.ConvTranspose2d(f[4], f[5], k[5], stride=s[5], padding=3,
                                         output_padding=1)
        self.pos_output = nn.Conv2d(f[5], 1, kernel_size=2)
        self.cos_output = nn.Conv2d(f[5], 1, kernel_size=2)
        self.sin_output = nn.Conv2d(f[5], 1, kernel_size=2)
        self.width_output = nn.Conv2d(f[5], 1, kernel_size=2)
        for module in self.modules():
            if isinstance(module, (nn.Conv2d, nn.ConvTranspose2d)):
                nn.init.xavier_uniform_(module.weight, gain=1)

    def forward(self, x):
        x = F.relu(self.conv1(x))
        x = F.relu(self.conv2(x))
        x = F.relu(self.conv3(x))
        x = F.relu(self.convt1(x))
        x = F.relu(self.convt2(x))
        x = F.relu(self.convt3(x))
        # The four 2x2 heads read the same full-size map (32 channels in GG-CNN): one
        # convolution with their weights stacked computes the same four maps and reads (and
        # back-propagates through) that map once instead of four times, 1.4x faster per
        # training step on CPU. The modules and the state dict stay GG-CNN's.
        heads = (self.pos_output, self.cos_output, self.sin_output, self.width_output)
        maps = F.conv2d(x, torch.cat([head.weight for head in heads]),
                        torch.cat([head.bias for head in heads]))
        return tuple(maps.split(1, dim=1))

    def compute_loss(self, x, targets, positive_weight=1.0, width_weight=1.0,
                     balance_crops=False):
        """GG-CNN's loss, the sum of the four per-map MSE terms, in GG-CNN's dict:
        ``{'loss': total, 'losses': {'p_loss', 'cos_loss', 'sin_loss', 'width_loss'},
        'pred': {'pos', 'cos', 'sin', 'width'}}``, computed in float32 also under autocast.
        The defaults are GG-CNN's loss exactly; three options change it (``torch_data.recipes``):

        * ``positive_weight`` w: in each of the four terms a labelled pixel (``pos > 0``) counts
          w times a background one, ``mean((1 + (w - 1) * [pos > 0]) * (q - pos)^2)``. With a few
          percent of labelled pixels the unweighted loss is smallest near a map of zeros.
        * ``balance_crops``: the extra weight of the labelled pixels is shared out per crop, so
          that every crop's labels weigh the same in total (the batch's mean labelled-pixel
          count): ``[pos > 0]`` above becomes ``[pos > 0] * mean_n / n_crop``. GG-CNN's
          evaluation counts each image once, but per pixel a large object with many labelled
          pixels outweighs a small one; a head that cannot yet tell them apart then predicts
          the large objects' openings everywhere.
        * ``width_weight``: the width term counts this many times (the total and
          ``losses['width_loss']``). GG-CNN divides the opening by a fixed 150 px, so where the
          rectangles are small in pixels the width term is small against the angle terms.
        """
        return self.loss_of(self(x), targets, positive_weight, width_weight, balance_crops)

    @staticmethod
    def loss_of(outputs, targets, positive_weight=1.0, width_weight=1.0, balance_crops=False):
        """``compute_loss`` of the network's outputs (the four maps ``forward`` returns), for
        callers that run the forward pass themselves (a DistributedDataParallel wrapper must)."""
        predictions = dict(zip(TARGET_MAPS, outputs))
        # The weights count labelled pixels, whatever quality value a recipe's map gives them.
        labelled = (targets[0] > 0).to(targets[0].dtype)
        weight = labelled
        if balance_crops:
            count = labelled.sum(dim=(1, 2, 3), keepdim=True)
            weight = labelled * (count.mean() / count.clamp(min=1.0))
        losses = {}
        for loss_name, name, target in zip(('p_loss', 'cos_loss', 'sin_loss', 'width_loss'),
                                           TARGET_MAPS, targets):
            squared = (predictions[name].float() - target) ** 2
            if positive_weight != 1.0:
                losses[loss_name] = ((1.0 + (positive_weight - 1.0) * weight) * squared).mean()
            else:
                losses[loss_name] = squared.mean()
        if width_weight != 1.0:
            losses['width_loss'] = width_weight * losses['width_loss']
        return {'loss': sum(losses.values()), 'losses': losses, 'pred': predictions}


def load_ggcnn(state_dict):
    """A GG-CNN with the input channels and filter sizes of ``state_dict`` (any recipe's
    checkpoint), its weights loaded."""
    encoder = [state_dict[f'{name}.weight'].shape[0] for name in ('conv1', 'conv2', 'conv3')]
    # A transposed convolution's weight is (in, out, kh, kw).
    decoder = [state_dict[f'{name}.weight'].shape[1] for name in ('convt1', 'convt2', 'convt3')]
    model = GGCNN(input_channels=state_dict['conv1.weight'].shape[1],
                  filter_sizes=tuple(encoder + decoder))
    model.load_state_dict(state_dict)
    return model


def count_parameters(model):
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
