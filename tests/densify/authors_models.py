"""Sparse-to-Dense in PyTorch with the authors' module names (test fixture).

Written independently of the C++ network and without torchvision, so the
C++ <-> Python comparison checks our layer order, padding, unpooling and
naming against a second implementation. Classes live in an importable module
(not __main__) so a pickled checkpoint can be read back by the converter.
"""
import collections
import math

import torch
import torch.nn as nn
import torch.nn.functional as F


class BasicBlock(nn.Module):
    expansion = 1

    def __init__(self, inplanes, planes, stride=1, downsample=None):
        super().__init__()
        self.conv1 = nn.Conv2d(inplanes, planes, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes)
        self.conv2 = nn.Conv2d(planes, planes, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(planes)
        self.downsample = downsample

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return F.relu(y + (x if self.downsample is None else self.downsample(x)))


class Bottleneck(nn.Module):
    expansion = 4

    def __init__(self, inplanes, planes, stride=1, downsample=None):
        super().__init__()
        self.conv1 = nn.Conv2d(inplanes, planes, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes)
        self.conv2 = nn.Conv2d(planes, planes, 3, stride, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(planes)
        self.conv3 = nn.Conv2d(planes, planes * 4, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(planes * 4)
        self.downsample = downsample

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = F.relu(self.bn2(self.conv2(y)))
        y = self.bn3(self.conv3(y))
        return F.relu(y + (x if self.downsample is None else self.downsample(x)))


class Unpool(nn.Module):
    """x2 zero insertion as a grouped transposed conv with a one-hot 2x2 kernel."""

    def __init__(self, channels):
        super().__init__()
        self.channels = channels

    def forward(self, x):
        w = torch.zeros(self.channels, 1, 2, 2, dtype=x.dtype)
        w[:, :, 0, 0] = 1
        return F.conv_transpose2d(x, w, stride=2, groups=self.channels)


def deconv_layer(c, k):
    return nn.Sequential(collections.OrderedDict([
        ("deconv%d" % k, nn.ConvTranspose2d(c, c // 2, k, 2, (k - 1) // 2, k % 2, bias=False)),
        ("batchnorm", nn.BatchNorm2d(c // 2)),
        ("relu", nn.ReLU()),
    ]))


def upconv_layer(c):
    return nn.Sequential(collections.OrderedDict([
        ("unpool", Unpool(c)),
        ("conv", nn.Conv2d(c, c // 2, 5, 1, 2, bias=False)),
        ("batchnorm", nn.BatchNorm2d(c // 2)),
        ("relu", nn.ReLU()),
    ]))


class UpProjModule(nn.Module):
    def __init__(self, c):
        super().__init__()
        o = c // 2
        self.unpool = Unpool(c)
        self.upper_branch = nn.Sequential(collections.OrderedDict([
            ("conv1", nn.Conv2d(c, o, 5, 1, 2, bias=False)),
            ("batchnorm1", nn.BatchNorm2d(o)),
            ("relu", nn.ReLU()),
            ("conv2", nn.Conv2d(o, o, 3, 1, 1, bias=False)),
            ("batchnorm2", nn.BatchNorm2d(o)),
        ]))
        self.bottom_branch = nn.Sequential(collections.OrderedDict([
            ("conv", nn.Conv2d(c, o, 5, 1, 2, bias=False)),
            ("batchnorm", nn.BatchNorm2d(o)),
        ]))

    def forward(self, x):
        x = self.unpool(x)
        return F.relu(self.upper_branch(x) + self.bottom_branch(x))


class Decoder(nn.Module):
    def __init__(self, kind, c):
        super().__init__()
        for i in range(1, 5):
            if kind in ("deconv2", "deconv3"):
                layer = deconv_layer(c, int(kind[-1]))
            elif kind == "upconv":
                layer = upconv_layer(c)
            else:
                layer = UpProjModule(c)
            setattr(self, "layer%d" % i, layer)
            c //= 2

    def forward(self, x):
        return self.layer4(self.layer3(self.layer2(self.layer1(x))))


class DepthwiseSeparable(nn.Module):
    """Our `depthwise` first layer (not in the authors' code): conv1.depthwise/pointwise."""

    def __init__(self, c):
        super().__init__()
        self.depthwise = nn.Conv2d(c, c, 7, 2, 3, groups=c, bias=False)
        self.pointwise = nn.Conv2d(c, 64, 1, bias=False)

    def forward(self, x):
        return self.pointwise(self.depthwise(x))


class ResNet(nn.Module):
    def __init__(self, layers, decoder, output_size, in_channels=4, first_layer="conv"):
        super().__init__()
        block = Bottleneck if layers >= 50 else BasicBlock
        counts = {18: [2, 2, 2, 2], 34: [3, 4, 6, 3], 50: [3, 4, 6, 3]}[layers]
        if first_layer == "depthwise":
            self.conv1 = DepthwiseSeparable(in_channels)
        else:
            self.conv1 = nn.Conv2d(in_channels, 64, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        inplanes = 64
        for i, n in enumerate(counts):
            planes = 64 * 2 ** i
            blocks = []
            for b in range(n):
                stride = 2 if (b == 0 and i > 0) else 1
                down = None
                if stride != 1 or inplanes != planes * block.expansion:
                    down = nn.Sequential(
                        nn.Conv2d(inplanes, planes * block.expansion, 1, stride, bias=False),
                        nn.BatchNorm2d(planes * block.expansion))
                blocks.append(block(inplanes, planes, stride, down))
                inplanes = planes * block.expansion
            setattr(self, "layer%d" % (i + 1), nn.Sequential(*blocks))
        c = inplanes
        self.conv2 = nn.Conv2d(c, c // 2, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(c // 2)
        self.decoder = Decoder(decoder, c // 2)
        self.conv3 = nn.Conv2d(c // 32, 1, 3, 1, 1, bias=False)
        self.output_size = output_size

    def forward(self, x):
        x = self.maxpool(F.relu(self.bn1(self.conv1(x))))
        x = self.layer4(self.layer3(self.layer2(self.layer1(x))))
        x = self.decoder(self.bn2(self.conv2(x)))
        x = self.conv3(x)
        return F.interpolate(x, size=self.output_size, mode="bilinear", align_corners=True)


def randomise(model, generator):
    """He-normal convs and random BN affine + running statistics."""
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d)):
                k = m.kernel_size[0] * m.kernel_size[1]
                n = k * (m.in_channels if isinstance(m, nn.ConvTranspose2d) else m.out_channels)
                m.weight.normal_(0, math.sqrt(2.0 / n), generator=generator)
            elif isinstance(m, nn.BatchNorm2d):
                c = m.num_features
                m.weight.copy_(0.5 + torch.rand(c, generator=generator))
                m.bias.copy_(0.1 * torch.randn(c, generator=generator))
                m.running_mean.copy_(0.1 * torch.randn(c, generator=generator))
                m.running_var.copy_(0.5 + torch.rand(c, generator=generator))
