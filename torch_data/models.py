"""GG-CNN (Morrison, Corke, Leitner, RSS 2018), as dougsm/ggcnn ``models/ggcnn.py``."""

import torch.nn.functional as F
from torch import nn

# (out channels, kernel, stride, padding) of the three encoder convolutions; the decoder mirrors
# them with transposed convolutions (output_padding 1), as in the reference implementation.
_FILTER_SIZES = (32, 16, 8, 8, 16, 32)
_KERNEL_SIZES = (9, 5, 3, 3, 5, 9)
_STRIDES = (3, 2, 2, 2, 2, 3)


class GGCNN(nn.Module):
    """Generative Grasping CNN: depth (N, C, H, W) -> (pos, cos2θ, sin2θ, width) maps.

    62,420 parameters for one input channel. The output has the input's size when H and W are
    multiples of 12 (e.g. 300 -> 100 -> 50 -> 25 -> 50 -> 100 -> 301 -> 300 via the 2x2 heads).
    """

    def __init__(self, input_channels=1):
        super().__init__()
        f, k, s = _FILTER_SIZES, _KERNEL_SIZES, _STRIDES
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
        return (self.pos_output(x), self.cos_output(x), self.sin_output(x),
                self.width_output(x))

    def compute_loss(self, x, targets):
        """GG-CNN's loss: the sum of the four per-map MSE terms. Returns (loss, parts, preds)."""
        pos, cos, sin, width = self(x)
        y_pos, y_cos, y_sin, y_width = targets
        parts = {
            'p_loss': F.mse_loss(pos, y_pos),
            'cos_loss': F.mse_loss(cos, y_cos),
            'sin_loss': F.mse_loss(sin, y_sin),
            'width_loss': F.mse_loss(width, y_width),
        }
        return sum(parts.values()), parts, (pos, cos, sin, width)


def count_parameters(model):
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
