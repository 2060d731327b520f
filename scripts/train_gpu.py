#!/usr/bin/env python3
"""Trains the s2d network on an accelerator (or a CPU) from a training pack.

The pack is what `s2d train --config C --pack P` writes: the frames config C
trains on, un-augmented, and C itself (docs/gpu_training.md). This script does
what `s2d train` does per draw -- the paper's augmentation, the samplers, the
classical fills the network reads -- so a few hundred packed frames feed a
long run, and writes an s2d model file that `--model` takes:

    python3 scripts/train_gpu.py train PACK -o OUT [--minutes 8] [--init M.s2dm]
    python3 scripts/train_gpu.py predict MODEL --rgb RGB.png --sparse SPARSE.png -o D.png
    python3 scripts/train_gpu.py inspect PACK [--draws 5]

`predict` runs this script's fills and network on one frame, as the `cnn`
backend does (the test suite compares the two). Needs PyTorch, NumPy, SciPy
(Delaunay) and OpenCV's Python module; nothing else.

Differences from `s2d train`, all deliberate: the frames are stored at the
network's resize height, so a zoomed augmentation resamples that and not the
full-size frame; ORB samples are detected on the augmented crop as there, but
with this OpenCV's ORB; sensor effects (synthetic frames) are frozen into the
pack once per frame; the random streams are not the C++ ones.
"""
import argparse
import math
import os
import signal
import struct
import sys
import time

import cv2
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import s2d_model_file  # noqa: E402

PACK_MAGIC = b"S2DPACK\0"
PACK_END = b"S2DEND\0\0"
PACK_VERSION = 2
MINMAX_LOGIT_OFFSET = 3.0  # ModelSpec::kMinMaxLogitOffset
SAMPLE_DISTANCE_CAP = 3.0  # ModelSpec::kSampleDistanceCap
FLT_MAX = np.float32(np.finfo(np.float32).max)


# ----------------------------------------------------------------------------
# Pack and settings


def parse_settings(text):
    """'key: value' lines -> dict of strings."""
    out = {}
    for line in text.splitlines():
        if line.strip():
            key, _, value = line.partition(":")
            out[key.strip()] = value.strip()
    return out


class Spec:
    """ModelSpec from its text (model_file.h), typed."""

    def __init__(self, text):
        self.text = text
        v = parse_settings(text)
        self.modality = v.get("modality", "rgbd")
        self.encoder_layers = int(v.get("encoder_layers", 18))
        self.first_layer = v.get("first_layer", "conv")
        self.decoder = v.get("decoder", "upproj")
        self.input_height = int(v.get("input_height", 228))
        self.input_width = int(v.get("input_width", 304))
        self.output_height = int(v.get("output_height", 228))
        self.output_width = int(v.get("output_width", 304))
        self.resize_height = int(v.get("resize_height", 240))
        self.rgb_mean = [float(x) for x in v.get("rgb_mean", "0.485, 0.456, 0.406").split(",")]
        self.rgb_std = [float(x) for x in v.get("rgb_std", "0.229, 0.224, 0.225").split(",")]
        self.depth_scale = float(v.get("depth_scale", 1))
        self.depth_prefill = v.get("depth_prefill", "none")
        self.predict_residual = v.get("predict_residual", "false") == "true"
        self.decoder_skips = v.get("decoder_skips", "false") == "true"
        self.sample_distance = v.get("sample_distance", "false") == "true"
        self.normalise_depth_to = float(v.get("normalise_depth_to", 0))

    def uses_rgb(self):
        return self.modality != "d"

    def uses_depth(self):
        return self.modality != "rgb"

    def depth_channels(self):
        if not self.uses_depth():
            return 0
        return {"bilateral+delaunay": 2, "bilateral+delaunay+minmax": 4}.get(self.depth_prefill, 1)

    def rgb_channels(self):
        return 3 if self.uses_rgb() else 0

    def input_channels(self):
        return self.rgb_channels() + self.depth_channels() + (1 if self.sample_distance else 0)


class Pack:
    """A training pack: spec, settings and frames (decoded on demand)."""

    def __init__(self, path):
        self.path = path
        data = open(path, "rb").read()
        pos = 0

        def take(n):
            nonlocal pos
            if pos + n > len(data):
                raise ValueError("%s: truncated at byte %d (a pack of %d bytes)" % (path, pos, len(data)))
            pos += n
            return data[pos - n:pos]

        def u32():
            return struct.unpack("<I", take(4))[0]

        if take(8) != PACK_MAGIC:
            raise ValueError("%s: not an s2d training pack (s2d train --pack writes them)" % path)
        version = u32()
        if version != PACK_VERSION:
            raise ValueError("%s: pack format %d, this script reads %d (write the pack anew with s2d train --pack)"
                             % (path, version, PACK_VERSION))
        self.spec = Spec(take(u32()).decode())
        self.settings = parse_settings(take(u32()).decode())
        self.frames = []  # (sensor, rgb bytes, depth bytes, [landmark arrays N x 3])
        self.parts = []  # the train_data part each frame was drawn from
        for _ in range(u32()):
            sensor = take(1)[0] == 1
            self.parts.append(u32())
            rgb = take(u32())
            depth = take(u32())
            sets = []
            for _ in range(u32()):
                n = u32()
                sets.append(np.frombuffer(take(12 * n), dtype="<f4").reshape(n, 3).copy())
            self.frames.append((sensor, rgb, depth, sets))
        if take(8) != PACK_END or pos != len(data):
            raise ValueError("%s: no end marker after %d frames" % (path, len(self.frames)))

    def frame(self, i):
        """-> (rgb HxWx3 uint8 RGB, depth HxW float32 m, sensor, landmark sets)."""
        sensor, rgb_bytes, depth_bytes, sets = self.frames[i]
        bgr = cv2.imdecode(np.frombuffer(rgb_bytes, np.uint8), cv2.IMREAD_COLOR)
        mm = cv2.imdecode(np.frombuffer(depth_bytes, np.uint8), cv2.IMREAD_UNCHANGED)
        if bgr is None or mm is None or mm.dtype != np.uint16 or mm.shape != bgr.shape[:2]:
            raise ValueError("%s: frame %d does not decode" % (self.path, i))
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), mm.astype(np.float32) / 1000.0, sensor, sets

    def get(self, key, cast=str):
        if key not in self.settings:
            raise ValueError("%s: setting %s missing" % (self.path, key))
        value = self.settings[key]
        return value == "true" if cast is bool else cast(value)


# ----------------------------------------------------------------------------
# Classical fills (densify/src/fills), on one frame: sparse float32 m, 0 = none


def mean_sample_spacing(sparse):
    n = int(np.count_nonzero(sparse > 0))
    if n == 0:
        return math.hypot(sparse.shape[1], sparse.shape[0])
    return math.sqrt(sparse.size / n)


def lround(x):
    return int(math.floor(x + 0.5)) if x >= 0 else -int(math.floor(-x + 0.5))


def fill_nearest(sparse):
    has = sparse > 0
    if not has.any():
        return np.zeros_like(sparse)
    off = np.where(has, 0, 255).astype(np.uint8)
    _, labels = cv2.distanceTransformWithLabels(off, cv2.DIST_L2, cv2.DIST_MASK_5,
                                                labelType=cv2.DIST_LABEL_PIXEL)
    depth_of_label = np.zeros(int(labels.max()) + 1, np.float32)
    depth_of_label[labels[has]] = sparse[has]
    return depth_of_label[labels]


def fill_delaunay(sparse, nearest):
    """Linear in inverse depth over the samples' Delaunay triangles, nearest outside."""
    from scipy.spatial import Delaunay, QhullError

    dense = nearest.copy()
    rows, cols = np.nonzero(sparse > 0)
    if len(rows) < 3:
        return dense
    points = np.stack([cols, rows], 1).astype(np.float64)
    try:
        tri = Delaunay(points)
    except QhullError:  # all collinear
        return dense
    h, w = sparse.shape
    lo = points.min(0).astype(int)
    hi = points.max(0).astype(int)
    yy, xx = np.mgrid[lo[1]:hi[1] + 1, lo[0]:hi[0] + 1]
    pixels = np.stack([xx.ravel(), yy.ravel()], 1).astype(np.float64)
    simplex = tri.find_simplex(pixels, tol=1e-9)
    inside = simplex >= 0
    s = simplex[inside]
    t = tri.transform[s]
    b = np.einsum("nij,nj->ni", t[:, :2], pixels[inside] - t[:, 2])
    bary = np.concatenate([b, 1 - b.sum(1, keepdims=True)], 1)
    inverse = 1.0 / sparse[rows, cols].astype(np.float64)
    value = (bary * inverse[tri.simplices[s]]).sum(1)
    ok = value > 0
    px = pixels[inside][ok].astype(int)
    dense[px[:, 1], px[:, 0]] = (1.0 / value[ok]).astype(np.float32)
    return dense


def fill_window_min_max(sparse, fallback):
    half = lround(mean_sample_spacing(sparse))
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (2 * half + 1, 2 * half + 1))
    has = sparse > 0
    window_max = cv2.dilate(np.where(has, sparse, 0).astype(np.float32), kernel)
    window_min = cv2.erode(np.where(has, sparse, FLT_MAX).astype(np.float32), kernel)
    uncovered = window_min == FLT_MAX
    window_max[uncovered] = fallback[uncovered]
    window_min[uncovered] = fallback[uncovered]
    return window_min, window_max


def sample_distance(sparse):
    has = sparse > 0
    if not has.any():
        return np.full(sparse.shape, SAMPLE_DISTANCE_CAP, np.float32)
    off = np.where(has, 0, 255).astype(np.uint8)
    distance = cv2.distanceTransform(off, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return np.minimum(distance / mean_sample_spacing(sparse), SAMPLE_DISTANCE_CAP).astype(np.float32)


BILATERAL_SIGMA_COLOUR = 20.0
BILATERAL_RADIUS_SIGMAS = 2.5
BILATERAL_MIN_WEIGHT = 1e-12


def fill_bilateral(rgb, sparse, nearest):
    """Joint bilateral interpolation (fills/bilateral.cc), on torch tensors of
    one frame: rgb 3 x H x W float (0..255), sparse and nearest H x W."""
    h, w = sparse.shape
    dense = nearest.clone()
    ys, xs = torch.nonzero(sparse > 0, as_tuple=True)
    n = len(ys)
    if n == 0:
        return dense
    sigma_s = max(1.0, math.sqrt(h * w / n))
    radius2 = (BILATERAL_RADIUS_SIGMAS * sigma_s) ** 2
    inv_2ss = 1.0 / (2 * sigma_s * sigma_s)
    inv_2sc = 1.0 / (2 * BILATERAL_SIGMA_COLOUR ** 2)
    q_xy = torch.stack([xs, ys], 1).to(rgb.dtype)
    q_rgb = rgb[:, ys, xs].t()
    q_depth = sparse[ys, xs]
    colours = rgb.reshape(3, -1).t()
    grid_y, grid_x = torch.meshgrid(torch.arange(h, device=rgb.device), torch.arange(w, device=rgb.device),
                                    indexing="ij")
    p_xy = torch.stack([grid_x.reshape(-1), grid_y.reshape(-1)], 1).to(rgb.dtype)
    out = dense.reshape(-1)
    chunk = 1 << 16 if rgb.is_cuda else 1 << 13  # pixels x samples per step: memory
    for start in range(0, h * w, chunk):
        p = p_xy[start:start + chunk]
        d2 = torch.cdist(p, q_xy).square()
        c2 = torch.cdist(colours[start:start + chunk], q_rgb).square()
        weight = torch.exp(-d2 * inv_2ss - c2 * inv_2sc) * (d2 <= radius2)
        sum_w = weight.sum(1)
        sum_wd = weight @ q_depth
        ok = sum_w > BILATERAL_MIN_WEIGHT
        part = out[start:start + chunk]
        part[ok] = sum_wd[ok] / sum_w[ok]
    dense[ys, xs] = q_depth
    return dense


def cpu_fills(spec, sparse):
    """The fills that run on a CPU worker: (nearest, delaunay, min, max) as
    needed by spec, and the sample-distance channel."""
    out = {}
    if spec.depth_prefill == "none" or not spec.uses_depth():
        pass
    elif spec.depth_prefill == "nearest":
        out["nearest"] = fill_nearest(sparse)
    elif spec.depth_prefill in ("delaunay", "bilateral", "bilateral+delaunay", "bilateral+delaunay+minmax"):
        out["nearest"] = fill_nearest(sparse)
        if spec.depth_prefill != "bilateral":
            out["delaunay"] = fill_delaunay(sparse, out["nearest"])
        if spec.depth_prefill == "bilateral+delaunay+minmax":
            out["min"], out["max"] = fill_window_min_max(sparse, out["delaunay"])
    else:
        raise ValueError("model.depth_prefill '%s' is not one this script fills" % spec.depth_prefill)
    if spec.sample_distance:
        out["distance"] = sample_distance(sparse)
    return out


def make_input(spec, rgb, sparse, fills):
    """Batch -> network input N x C x H x W (MakeInputTensor). rgb N x 3 x H x W
    float 0..255, sparse N x H x W m, fills: dict of N x H x W tensors."""
    parts = []
    if spec.uses_rgb():
        mean = torch.tensor(spec.rgb_mean, device=rgb.device).view(1, 3, 1, 1)
        std = torch.tensor(spec.rgb_std, device=rgb.device).view(1, 3, 1, 1)
        parts.append((rgb / 255.0 - mean) / std)
    if spec.uses_depth():
        p = spec.depth_prefill
        if p == "none":
            depth = [sparse]
        elif p in ("nearest", "delaunay"):
            depth = [fills[p]]
        else:
            bilateral = torch.stack([fill_bilateral(rgb[i], sparse[i], fills["nearest"][i])
                                     for i in range(len(sparse))])
            depth = [bilateral]
            if p != "bilateral":
                depth.append(fills["delaunay"])
            if p == "bilateral+delaunay+minmax":
                depth += [fills["min"], fills["max"]]
        for d in depth:
            parts.append(torch.where(d > 0, d * spec.depth_scale, torch.zeros_like(d)).unsqueeze(1))
    if spec.sample_distance:
        parts.append(fills["distance"].unsqueeze(1))
    return torch.cat(parts, 1)


# ----------------------------------------------------------------------------
# The network (densify/src/network.cc; parameter names as there)


def conv(cin, cout, k, stride=1, pad=0, groups=1):
    return nn.Conv2d(cin, cout, k, stride, pad, groups=groups, bias=False)


class Block(nn.Module):
    def __init__(self, cin, planes, stride, bottleneck):
        super().__init__()
        out = planes * (4 if bottleneck else 1)
        self.bottleneck = bottleneck
        if bottleneck:
            self.conv1, self.bn1 = conv(cin, planes, 1), nn.BatchNorm2d(planes)
            self.conv2, self.bn2 = conv(planes, planes, 3, stride, 1), nn.BatchNorm2d(planes)
            self.conv3, self.bn3 = conv(planes, out, 1), nn.BatchNorm2d(out)
        else:
            self.conv1, self.bn1 = conv(cin, planes, 3, stride, 1), nn.BatchNorm2d(planes)
            self.conv2, self.bn2 = conv(planes, planes, 3, 1, 1), nn.BatchNorm2d(planes)
        self.downsample = (nn.Sequential(conv(cin, out, 1, stride), nn.BatchNorm2d(out))
                           if stride != 1 or cin != out else None)

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        if self.bottleneck:
            y = self.bn3(self.conv3(F.relu(y)))
        return F.relu(y + (self.downsample(x) if self.downsample is not None else x))


def unpool(x):
    """Zero insertion x2: each value to the top-left of its 2x2 cell."""
    n, c, h, w = x.shape
    out = x.new_zeros(n, c, h, 2, w, 2)
    out[:, :, :, 0, :, 0] = x
    return out.view(n, c, 2 * h, 2 * w)


class Branch(nn.Module):
    pass


class DecoderLayer(nn.Module):
    def __init__(self, kind, cin):
        super().__init__()
        out = cin // 2
        self.kind = kind
        if kind in ("deconv2", "deconv3"):
            k = 2 if kind == "deconv2" else 3
            setattr(self, kind, nn.ConvTranspose2d(cin, out, k, 2, (k - 1) // 2, k % 2, bias=False))
            self.batchnorm = nn.BatchNorm2d(out)
        elif kind == "upconv":
            self.conv, self.batchnorm = conv(cin, out, 5, 1, 2), nn.BatchNorm2d(out)
        elif kind == "upproj":
            self.upper_branch = Branch()
            self.upper_branch.conv1 = conv(cin, out, 5, 1, 2)
            self.upper_branch.batchnorm1 = nn.BatchNorm2d(out)
            self.upper_branch.conv2 = conv(out, out, 3, 1, 1)
            self.upper_branch.batchnorm2 = nn.BatchNorm2d(out)
            self.bottom_branch = Branch()
            self.bottom_branch.conv = conv(cin, out, 5, 1, 2)
            self.bottom_branch.batchnorm = nn.BatchNorm2d(out)
        else:
            raise ValueError("decoder '%s' is not one of deconv2, deconv3, upconv, upproj" % kind)

    def forward(self, x):
        if self.kind in ("deconv2", "deconv3"):
            return F.relu(self.batchnorm(getattr(self, self.kind)(x)))
        u = unpool(x)
        if self.kind == "upconv":
            return F.relu(self.batchnorm(self.conv(u)))
        up, bottom = self.upper_branch, self.bottom_branch
        upper = up.batchnorm2(up.conv2(F.relu(up.batchnorm1(up.conv1(u)))))
        return F.relu(upper + bottom.batchnorm(bottom.conv(u)))


class Decoder(nn.Module):
    pass


class SparseToDense(nn.Module):
    def __init__(self, spec):
        super().__init__()
        self.spec = spec
        cin = spec.input_channels()
        if spec.first_layer == "depthwise":
            self.conv1 = Branch()
            self.conv1.depthwise = conv(cin, cin, 7, 2, 3, groups=cin)
            self.conv1.pointwise = conv(cin, 64, 1)
        else:
            self.conv1 = conv(cin, 64, 7, 2, 3)
        self.bn1 = nn.BatchNorm2d(64)
        bottleneck = spec.encoder_layers >= 50
        counts = [2, 2, 2, 2] if spec.encoder_layers == 18 else [3, 4, 6, 3]
        expansion = 4 if bottleneck else 1
        channels = 64
        for layer in range(4):
            planes = 64 << layer
            blocks = []
            for b in range(counts[layer]):
                blocks.append(Block(channels, planes, 2 if (b == 0 and layer > 0) else 1, bottleneck))
                channels = planes * expansion
            setattr(self, "layer%d" % (layer + 1), nn.Sequential(*blocks))
        self.conv2 = conv(channels, channels // 2, 1)
        self.bn2 = nn.BatchNorm2d(channels // 2)
        self.decoder = Decoder()
        d = channels // 2
        for layer in range(4):
            setattr(self.decoder, "layer%d" % (layer + 1), DecoderLayer(spec.decoder, d))
            d //= 2
            if spec.decoder_skips:
                skip_in = 64 if layer == 3 else (256 >> layer) * expansion
                setattr(self.decoder, "skip%d" % (layer + 1), nn.Conv2d(skip_in, d, 1, bias=True))
        head = spec.depth_channels() if spec.predict_residual else 1
        self.conv3 = conv(d, head, 3, 1, 1)
        with torch.no_grad():
            for m in self.modules():
                if isinstance(m, nn.Conv2d):
                    m.weight.normal_(0, math.sqrt(2.0 / (m.kernel_size[0] * m.kernel_size[1] * m.out_channels)))
                elif isinstance(m, nn.ConvTranspose2d):
                    m.weight.normal_(0, math.sqrt(2.0 / (m.kernel_size[0] * m.kernel_size[1] * m.in_channels)))
            if spec.predict_residual:
                self.conv3.weight.zero_()
            if spec.decoder_skips:
                for layer in range(4):
                    skip = getattr(self.decoder, "skip%d" % (layer + 1))
                    skip.weight.zero_()
                    skip.bias.zero_()

    def forward(self, x, output_size=None):
        spec = self.spec
        out_h, out_w = output_size or (spec.output_height, spec.output_width)
        if spec.normalise_depth_to > 0:
            rgb, k = spec.rgb_channels(), spec.depth_channels()
            with torch.no_grad():
                d0 = x[:, rgb:rgb + 1]
                has = (d0 > 0).to(x.dtype)
                mean = (d0 * has).sum((1, 2, 3), keepdim=True) / has.sum((1, 2, 3), keepdim=True).clamp_min(1)
                scale = torch.where(mean > 0, mean / (spec.normalise_depth_to * spec.depth_scale),
                                    torch.ones_like(mean))
            x = torch.cat([x[:, :rgb], x[:, rgb:rgb + k] / scale, x[:, rgb + k:]], 1)
            return self.layers(x, out_h, out_w) * scale
        return self.layers(x, out_h, out_w)

    def layers(self, x, out_h, out_w):
        spec = self.spec
        k = spec.depth_channels()
        prefilled = x[:, spec.rgb_channels():spec.rgb_channels() + k] if spec.predict_residual else None
        if spec.first_layer == "chandrop" and self.training:
            x = x * torch.bernoulli(torch.full((x.shape[0], x.shape[1], 1, 1), 0.8, device=x.device, dtype=x.dtype))
        if spec.first_layer == "depthwise":
            x = self.conv1.pointwise(self.conv1.depthwise(x))
        else:
            x = self.conv1(x)
        x = F.relu(self.bn1(x))
        features = [x]
        x = F.max_pool2d(x, 3, 2, 1)
        for layer in range(4):
            x = getattr(self, "layer%d" % (layer + 1))(x)
            if layer < 3:
                features.append(x)
        x = self.bn2(self.conv2(x))
        for i in range(4):
            x = getattr(self.decoder, "layer%d" % (i + 1))(x)
            if spec.decoder_skips:
                f = features[3 - i]
                x = x[:, :, :f.shape[2], :f.shape[3]] + getattr(self.decoder, "skip%d" % (i + 1))(f)
        x = F.interpolate(self.conv3(x), size=(out_h, out_w), mode="bilinear", align_corners=True)
        if prefilled is None:
            return x
        if prefilled.shape[2:] != (out_h, out_w):
            prefilled = F.interpolate(prefilled, size=(out_h, out_w), mode="bilinear", align_corners=True)
        if k == 1:
            return x + prefilled
        bilateral, delaunay = prefilled[:, 0:1], prefilled[:, 1:2]
        correction = x[:, 1:2]
        if k == 2:
            return delaunay + torch.sigmoid(x[:, 0:1]) * (bilateral - delaunay) + correction
        logits = torch.cat([x[:, 0:1], torch.zeros_like(correction), x[:, 2:4] - MINMAX_LOGIT_OFFSET], 1)
        return (torch.softmax(logits, 1) * prefilled).sum(1, keepdim=True) + correction


def file_tensors(net):
    """Parameters and buffers as the model file holds them."""
    return [(name, t.detach().float().cpu().numpy()) for name, t in net.state_dict().items()
            if not name.endswith("num_batches_tracked")]


def load_model_file(path, net=None):
    """-> net with the file's weights (a new net of the file's spec if None)."""
    _, spec_text, _, tensors = s2d_model_file.read(path)
    if net is None:
        net = SparseToDense(Spec(spec_text))
    state = net.state_dict()
    given = dict(tensors)
    for name, value in state.items():
        if name.endswith("num_batches_tracked"):
            continue
        if name not in given:
            raise ValueError("%s: tensor %s %s is missing, but the network needs it" % (path, name, list(value.shape)))
        if tuple(given[name].shape) != tuple(value.shape):
            raise ValueError("%s: tensor %s has shape %s but the network expects %s (this script does "
                             "no net surgery: start such a run with s2d train)"
                             % (path, name, list(given[name].shape), list(value.shape)))
        value.copy_(torch.from_numpy(given.pop(name)))
    if given:
        raise ValueError("%s: tensor %s is not part of the network" % (path, next(iter(given))))
    return net


# ----------------------------------------------------------------------------
# One training draw (MakeTrainSample): augmentation, samples, fills


def augment_transform(size, scale, rotation_deg, flip, resize_height, crop):
    """AugmentTransform (augmentation.cc): 2x3 source -> crop pixel map."""
    w, h = size
    base = resize_height / h
    k = base * scale
    scaled_w, scaled_h = round(w * base) * scale, round(h * base) * scale
    src_cx, src_cy = w / 2.0 - 0.5, h / 2.0 - 0.5
    dst_cx, dst_cy = scaled_w / 2.0 - 0.5, scaled_h / 2.0 - 0.5
    x0, y0 = math.floor((scaled_w - crop[0]) / 2.0), math.floor((scaled_h - crop[1]) / 2.0)
    a = math.radians(rotation_deg)
    c, s = math.cos(a) * k, math.sin(a) * k
    m = np.array([[c, s, 0.0], [-s, c, 0.0]])
    m[0, 2] = dst_cx - x0 - (c * src_cx + s * src_cy)
    m[1, 2] = dst_cy - y0 - (-s * src_cx + c * src_cy)
    if flip:
        m[0] = -m[0]
        m[0, 2] += crop[0] - 1
    return m


def color_jitter(rgb, brightness, contrast, saturation):
    f = rgb.astype(np.float32) * brightness
    mean_grey = cv2.cvtColor(f, cv2.COLOR_RGB2GRAY).mean()
    f = (f - mean_grey) * contrast + mean_grey
    grey3 = cv2.cvtColor(cv2.cvtColor(f, cv2.COLOR_RGB2GRAY), cv2.COLOR_GRAY2RGB)
    f = grey3 + (f - grey3) * saturation
    return np.clip(np.rint(f), 0, 255).astype(np.uint8)


def top_scoring(scored, m, rng):
    """The m highest (score, index) pairs, ties broken at random."""
    if len(scored) == 0:
        return scored
    keys = rng.random(len(scored))
    order = np.lexsort((keys, -scored[:, 0]))
    return scored[order[:m]]


def detect_with_depth(depth, rgb, orb):
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    seen = set()
    scored = []
    for kp in orb.detect(grey, None):
        c, r = lround(kp.pt[0]), lround(kp.pt[1])
        if 0 <= r < depth.shape[0] and 0 <= c < depth.shape[1] and depth[r, c] > 0:
            index = r * depth.shape[1] + c
            if index not in seen:
                seen.add(index)
                scored.append((kp.response, index))
    return np.array(scored, np.float64).reshape(-1, 2)


def keep_indices(depth, indices):
    sparse = np.zeros_like(depth)
    flat = np.asarray(indices, np.int64)
    sparse.reshape(-1)[flat] = depth.reshape(-1)[flat]
    return sparse


def sample_sparse(depth, rgb, method, m, rng):
    """SampleSparseDepth for one method and count."""
    valid = np.flatnonzero(depth.reshape(-1) > 0)
    if method == "uniform":
        p = min(1.0, m / max(1, len(valid)))
        return keep_indices(depth, valid[rng.random(len(valid)) < p])
    if method == "exact":
        return keep_indices(depth, rng.choice(valid, min(m, len(valid)), replace=False))
    if method == "orb":
        orb = cv2.ORB_create(max(4 * m, 500), 1.2, 8, 15, 0, 2, cv2.ORB_HARRIS_SCORE, 31, 10)
        return keep_indices(depth, top_scoring(detect_with_depth(depth, rgb, orb), m, rng)[:, 1])
    if method == "vo":
        orb = cv2.ORB_create(max(6 * m, 1000), 1.2, 4, 15, 0, 2, cv2.ORB_FAST_SCORE, 31, 12)
        scored = detect_with_depth(depth, rgb, orb)
        h, w = depth.shape
        r, c = scored[:, 1].astype(np.int64) // w, scored[:, 1].astype(np.int64) % w
        cell = np.minimum(5, r * 6 // h) * 8 + np.minimum(7, c * 8 // w)
        share = max(1, (m + 47) // 48)
        kept = [top_scoring(scored[cell == k], share, rng) for k in range(48)]
        return keep_indices(depth, top_scoring(np.concatenate(kept), m, rng)[:, 1])
    raise ValueError("sampler '%s': this script samples uniform, exact, orb and vo" % method)


def warp_landmarks(samples, transform, crop, scale):
    """A keyframe's landmarks (stored pixels, metres) into the crop; the nearer wins a pixel."""
    sparse = np.zeros((crop[1], crop[0]), np.float32)
    uv1 = np.concatenate([samples[:, :2], np.ones((len(samples), 1), np.float32)], 1)
    xy = np.rint(uv1 @ transform.T).astype(np.int64)  # lround up to ties
    z = samples[:, 2] / scale
    ok = (xy[:, 0] >= 0) & (xy[:, 1] >= 0) & (xy[:, 0] < crop[0]) & (xy[:, 1] < crop[1]) & (z > 0)
    for (x, y), d in zip(xy[ok], z[ok]):
        if sparse[y, x] == 0 or d < sparse[y, x]:
            sparse[y, x] = d
    return sparse


def mask_near_depth_edges(depth, margin):
    """MaskNearDepthEdges (training_data.cc): no loss within margin px of a depth edge or hole."""
    holes = depth <= 0
    lowest = cv2.erode(np.where(holes, FLT_MAX, depth).astype(np.float32), None)
    highest = cv2.dilate(depth, None)
    hole_border = (cv2.dilate(holes.astype(np.uint8), None) > 0) & ~holes
    with np.errstate(over="ignore"):  # 1.1 x FLT_MAX beside holes is inf, as in the C++
        band = ((highest > np.float32(1.1) * lowest) & ~holes) | hole_border
    band = cv2.dilate(band.astype(np.uint8), cv2.getStructuringElement(
        cv2.MORPH_RECT, (2 * margin + 1, 2 * margin + 1))) > 0
    out = depth.copy()
    out[band] = 0
    return out


class Draws(torch.utils.data.IterableDataset):
    """Endless training draws from a pack, one random stream per worker."""

    def __init__(self, pack, seed):
        self.pack, self.seed = pack, seed
        s = pack.get
        self.spec = pack.spec
        self.crop = (self.spec.input_width, self.spec.input_height)
        self.augment = s("augment.enabled", bool)
        self.scale_range = (s("augment.scale_min", float), s("augment.scale_max", float))
        self.rotation = s("augment.rotation_deg", float)
        self.jitter = (s("augment.jitter_min", float), s("augment.jitter_max", float))
        self.flip = s("augment.flip_probability", float)
        self.methods = s("sampler.method").split("+")
        self.count = (s("sampler.num_samples", int), s("sampler.num_samples_max", int))
        self.noise_std = s("sampler.depth_noise_std_m", float)
        self.noise_rel = s("sampler.depth_noise_rel", float)
        self.landmark_share = s("landmark_samples_share", float)
        self.edge_margin = s("sensor_edge_margin_px", int)
        self.weights = self.frame_weights()

    def frame_weights(self):
        """Each part's packed frames get the part's share of the draws, as
        s2d train gives it to the part's frames (train_weights)."""
        shares = [float(x) for x in self.pack.get("pack.part_shares").split(",")]
        parts = np.array(self.pack.parts)
        if parts.max() >= len(shares):
            raise ValueError("%s: a frame of part %d, but pack.part_shares has %d" % (self.pack.path, parts.max(), len(shares)))
        counts = np.bincount(parts, minlength=len(shares))
        w = np.array([shares[k] / counts[k] for k in parts])
        return w / w.sum()

    def draw(self, rng):
        spec = self.spec
        i = int(rng.choice(len(self.weights), p=self.weights))
        rgb, depth, sensor, landmark_sets = self.pack.frame(i)
        u = rng.random(6)
        scale, rot, flip, jit = 1.0, 0.0, False, (1.0, 1.0, 1.0)
        if self.augment:
            scale = self.scale_range[0] + (self.scale_range[1] - self.scale_range[0]) * u[0]
            rot = self.rotation * (2 * u[1] - 1)
            flip = u[2] < self.flip
            jit = tuple(self.jitter[0] + (self.jitter[1] - self.jitter[0]) * v for v in u[3:])
        m = augment_transform((rgb.shape[1], rgb.shape[0]), scale, rot, flip, spec.resize_height, self.crop)
        rgb_c = cv2.warpAffine(rgb, m, self.crop, flags=cv2.INTER_LINEAR, borderValue=0)
        if jit != (1.0, 1.0, 1.0):
            rgb_c = color_jitter(rgb_c, *jit)
        depth_c = cv2.warpAffine(depth, m, self.crop, flags=cv2.INTER_NEAREST, borderValue=0) / scale
        sparse, source = None, "landmarks"
        if landmark_sets and self.landmark_share > 0 and rng.random() < self.landmark_share:
            sparse = warp_landmarks(landmark_sets[int(rng.integers(len(landmark_sets)))], m, self.crop, scale)
        if sparse is None:
            lo, hi = self.count
            n = lo if hi <= lo else int(round(math.exp(math.log(lo) + (math.log(hi) - math.log(lo)) * rng.random())))
            source = self.methods[int(rng.integers(len(self.methods)))]
            sparse = sample_sparse(depth_c, rgb_c, source, n, rng)
            if self.noise_std > 0 or self.noise_rel > 0:
                has = sparse > 0
                noisy = sparse[has] * (1 + self.noise_rel * rng.standard_normal(has.sum()))
                noisy += self.noise_std * rng.standard_normal(has.sum())
                sparse[has] = np.maximum(noisy, 1e-3)
        if sensor and self.edge_margin > 0:
            depth_c = mask_near_depth_edges(depth_c, self.edge_margin)
        item = {"rgb": np.ascontiguousarray(rgb_c.transpose(2, 0, 1)), "sparse": sparse.astype(np.float32),
                "target": depth_c.astype(np.float32)}
        item.update(cpu_fills(spec, item["sparse"]))
        return item, {"frame": i, "sensor": sensor, "samples": source}

    def __iter__(self):
        info = torch.utils.data.get_worker_info()
        rng = np.random.default_rng([self.seed, info.id if info else 0])
        while True:
            yield self.draw(rng)[0]


# ----------------------------------------------------------------------------
# Training


def loss_fn(kind, pred, target, fills=None):
    """MaskedLoss (training.cc). fills: N x 2 x H x W, the bilateral and
    Delaunay channels of the input, for rmse_vs_fill (BetterFillRmse)."""
    valid = target > 0
    err = (pred - target)[valid]
    if kind == "l1":
        return err.abs().mean()
    if kind == "l2":
        return err.square().mean()
    if kind == "berhu":
        c = (0.2 * err.abs().max()).detach().clamp_min(1e-6)
        a = err.abs()
        return torch.where(a <= c, a, (a * a + c * c) / (2 * c)).mean()
    if kind in ("rmse", "rmse_vs_fill"):
        count = valid.sum((1, 2, 3)).clamp_min(1)
        rmse = (((pred - target).square() * valid).sum((1, 2, 3)) / count + 1e-8).sqrt()
        has = valid.sum((1, 2, 3)) > 0
        if kind == "rmse":
            return rmse[has].mean()
        with torch.no_grad():
            fill_sq = ((fills - target).square() * valid).sum((2, 3)) / count.view(-1, 1)
            weight = fill_sq.min(1).values.sqrt().clamp_min(1e-3).reciprocal()[has]
        return (rmse[has] * weight).sum() / weight.sum()
    raise ValueError("loss '%s' is not l1, l2, berhu, rmse or rmse_vs_fill" % kind)


def save_atomic(obj, path):
    tmp = path + ".tmp%d" % os.getpid()
    torch.save(obj, tmp)
    os.replace(tmp, path)


def export(net, spec, path, notes, fp16=True):
    s2d_model_file.write(path, spec.text, file_tensors(net), fp16=fp16, notes=notes)


def train(args):
    pack = Pack(args.pack)
    spec = pack.spec
    device = torch.device(args.device if args.device else ("cuda" if torch.cuda.is_available() else "cpu"))
    os.makedirs(args.output, exist_ok=True)
    checkpoint_path = os.path.join(args.output, "checkpoint.pt")
    net = SparseToDense(spec)
    if args.init:
        load_model_file(args.init, net)
    net.to(device).train()
    # bf16 autocast and channels-last tensors: the fast path on a GPU; --bf16
    # takes it on any device (the tests run it on a CPU).
    fast = (device.type == "cuda" or args.bf16) and not args.fp32
    if fast:
        net = net.to(memory_format=torch.channels_last)
    lr0 = args.lr if args.lr else pack.get("learning_rate", float)
    optimiser = torch.optim.SGD(net.parameters(), lr=lr0, momentum=pack.get("momentum", float),
                                weight_decay=pack.get("weight_decay", float), nesterov=pack.get("nesterov", bool))
    step, seconds_done = 0, 0.0
    if args.resume:
        state = torch.load(checkpoint_path, map_location=device)
        net.load_state_dict(state["net"])
        optimiser.load_state_dict(state["optimiser"])
        step, seconds_done = state["step"], state["seconds"]
        print("resumed at step %d (%.1f min done)" % (step, seconds_done / 60), flush=True)
    budget = args.minutes * 60.0
    # The config's step decay, stretched over this run: the budget stands for
    # its `epochs`, and the lr drops every `lr_step_epochs` of them.
    epochs = max(1, pack.get("epochs", int))
    step_epochs = max(1, pack.get("lr_step_epochs", int))
    decay = pack.get("lr_decay", float)
    loss_kind = pack.get("loss")
    batch = args.batch if args.batch else pack.get("batch_size", int)
    workers = args.workers if args.workers >= 0 else max(1, (os.cpu_count() or 2) - 1)
    parallel = {"persistent_workers": True, "prefetch_factor": 4} if workers > 0 else {}
    # Seeded by the step it starts at: a resumed run draws anew, not the
    # draws an uninterrupted run would have made (`s2d train` resumes exactly).
    loader = torch.utils.data.DataLoader(Draws(pack, args.seed * 1000003 + step), batch_size=batch, num_workers=workers,
                                         pin_memory=device.type == "cuda", **parallel)
    stop = {"now": False}
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))
    log = open(os.path.join(args.output, "loss_log.csv"), "a")
    if step == 0:
        log.write("step,seconds,lr,loss,images_per_second\n")
    start = time.time()
    last_checkpoint = start
    window_loss, window_images, window_start = 0.0, 0, start

    def checkpoint():
        save_atomic({"net": net.state_dict(), "optimiser": optimiser.state_dict(), "step": step,
                     "seconds": seconds_done + time.time() - start}, checkpoint_path)

    for item in loader:
        elapsed = seconds_done + time.time() - start
        if stop["now"] or elapsed >= budget or (args.steps and step >= args.steps):
            break
        progress = elapsed / budget if not args.steps else step / args.steps
        lr = lr0 * decay ** int(min(progress, 0.999999) * epochs / step_epochs)
        for g in optimiser.param_groups:
            g["lr"] = lr
        rgb = item["rgb"].to(device, non_blocking=True).float()
        sparse = item["sparse"].to(device, non_blocking=True)
        target = item["target"].to(device, non_blocking=True).unsqueeze(1)
        fills = {k: v.to(device, non_blocking=True) for k, v in item.items() if k not in ("rgb", "sparse", "target")}
        with torch.no_grad():
            x = make_input(spec, rgb, sparse, fills)
        if fast:
            x = x.contiguous(memory_format=torch.channels_last)
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=fast):
            pred = net(x)
        gated_fills = x[:, spec.rgb_channels():spec.rgb_channels() + 2].float()
        loss = loss_fn(loss_kind, pred.float(), target, gated_fills if loss_kind == "rmse_vs_fill" else None)
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        step += 1
        window_loss += loss.item()
        window_images += len(rgb)
        now = time.time()
        if now - window_start >= args.log_seconds:
            rate = window_images / (now - window_start)
            mean_loss = window_loss / max(1, window_images / len(rgb))
            print("step %d  %.1f / %.1f min  lr %.5f  loss %.4f  %.1f images/s"
                  % (step, (seconds_done + now - start) / 60, args.minutes, lr, mean_loss, rate), flush=True)
            log.write("%d,%.1f,%g,%.5f,%.2f\n" % (step, seconds_done + now - start, lr, mean_loss, rate))
            log.flush()
            window_loss, window_images, window_start = 0.0, 0, now
        if now - last_checkpoint >= args.checkpoint_minutes * 60:
            checkpoint()
            last_checkpoint = now
    checkpoint()
    net.eval()
    model_path = os.path.join(args.output, "model.s2dm")
    notes = ("trained by scripts/train_gpu.py on %s, %d steps of batch %d (%.1f min), pack %s (%d frames), init %s"
             % (torch.cuda.get_device_name(device) if device.type == "cuda" else "cpu", step, batch,
                (seconds_done + time.time() - start) / 60, os.path.basename(args.pack), len(pack.frames),
                args.init or "random"))
    export(net, spec, model_path, notes, fp16=not args.fp32_export)
    print("model: %s (%s)" % (model_path, notes), flush=True)


# ----------------------------------------------------------------------------
# Prediction on one frame, as the cnn backend does (densify/src/cnn_backend.cc)


def resize_sparse(sparse, size):
    """ResizeSparseDepth: each sample to the resized pixel containing it, the nearer wins."""
    w, h = size
    out = np.zeros((h, w), np.float32)
    ys, xs = np.nonzero(sparse > 0)
    ty = np.minimum(h - 1, np.floor((ys + 0.5) * h / sparse.shape[0]).astype(int))
    tx = np.minimum(w - 1, np.floor((xs + 0.5) * w / sparse.shape[1]).astype(int))
    for y, x, d in zip(ty, tx, sparse[ys, xs]):
        if out[y, x] == 0 or d < out[y, x]:
            out[y, x] = d
    return out


def predict(args):
    net = load_model_file(args.model).eval()
    spec = net.spec
    bgr = cv2.imread(args.rgb, cv2.IMREAD_COLOR)
    raw = cv2.imread(args.sparse, cv2.IMREAD_UNCHANGED)
    if bgr is None or raw is None:
        raise ValueError("cannot read %s" % (args.rgb if bgr is None else args.sparse))
    rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    sparse = raw.astype(np.float32) / args.sparse_scale
    h, w = sparse.shape
    scale = spec.resize_height / h
    if w * scale < spec.input_width:
        scale = spec.input_width / w
    if h * scale < spec.input_height:
        scale = spec.input_height / h
    size = (max(1, lround(w * scale)), max(1, lround(h * scale)))
    rgb_r = cv2.resize(rgb, size, interpolation=cv2.INTER_LINEAR)
    sparse_r = resize_sparse(sparse, size)
    out_h = max(1, lround(size[1] * spec.output_height / spec.input_height))
    out_w = max(1, lround(size[0] * spec.output_width / spec.input_width))
    fills = {k: torch.from_numpy(v).unsqueeze(0) for k, v in cpu_fills(spec, sparse_r).items()}
    with torch.no_grad():
        x = make_input(spec, torch.from_numpy(rgb_r.transpose(2, 0, 1).copy()).float().unsqueeze(0),
                       torch.from_numpy(sparse_r).unsqueeze(0), fills)
        depth = net(x, (out_h, out_w))[0, 0].numpy() / spec.depth_scale
    if depth.shape != (h, w):
        depth = cv2.resize(depth, (w, h), interpolation=cv2.INTER_LINEAR)
    mm = np.clip(np.rint(depth * 1000), 0, 65535).astype(np.uint16)
    tmp = args.output + ".tmp%d.png" % os.getpid()
    if not cv2.imwrite(tmp, mm):
        raise ValueError("cannot write %s" % args.output)
    os.replace(tmp, args.output)
    print("depth: %s (%dx%d, median %.3f m)" % (args.output, w, h, float(np.median(depth))))


def inspect(args):
    """What a pack holds, and what draws from it look like."""
    pack = Pack(args.pack)
    spec = pack.spec
    sensor = sum(f[0] for f in pack.frames)
    sets = sum(len(f[3]) for f in pack.frames)
    with_sets = sum(1 for f in pack.frames if f[3])
    rgb, _, _, _ = pack.frame(0)
    print("pack: %s, %d frames (%d from sensors, %d rendered), %d VO landmark sets on %d frames, stored %dx%d"
          % (args.pack, len(pack.frames), sensor, len(pack.frames) - sensor, sets, with_sets, rgb.shape[1],
             rgb.shape[0]))
    print("model: %s resnet%d %s, depth_prefill %s, input %dx%d"
          % (spec.modality, spec.encoder_layers, spec.decoder, spec.depth_prefill, spec.input_width,
             spec.input_height))
    print("sampler: %s, %s..%s samples; landmark share %s; loss %s"
          % (pack.get("sampler.method"), pack.get("sampler.num_samples"), pack.get("sampler.num_samples_max"),
             pack.get("landmark_samples_share"), pack.get("loss")))
    draws = Draws(pack, args.seed)
    parts = np.array(pack.parts)
    for k in np.unique(parts):  # parts --pack-frames left no frame of are not drawn
        print("part %d: %d frames (%s), %.1f %% of the draws"
              % (k, int((parts == k).sum()), "sensor" if pack.frames[int(np.argmax(parts == k))][0] else "rendered",
                 100 * draws.weights[parts == k].sum()))
    rng = np.random.default_rng(args.seed)
    for k in range(args.draws):
        item, meta = draws.draw(rng)
        sparse, target = item["sparse"], item["target"]
        both = (sparse > 0) & (target > 0)
        error = np.median(np.abs(sparse[both] - target[both]) / target[both]) if both.any() else float("nan")
        print("draw %d: frame %d (%s), samples %d (%s), target valid %.1f %%, sample error median %.4f"
              % (k, meta["frame"], "sensor" if meta["sensor"] else "rendered", int((sparse > 0).sum()),
                 meta["samples"], 100.0 * (target > 0).mean(), error))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    t = sub.add_parser("train", help="train from a pack (s2d train --pack)")
    t.add_argument("pack")
    t.add_argument("-o", "--output", required=True, help="folder: model.s2dm, checkpoint.pt, loss_log.csv")
    t.add_argument("--minutes", type=float, default=8.0, help="training time budget (wall clock)")
    t.add_argument("--steps", type=int, default=0, help="stop after this many steps instead (0 = by time)")
    t.add_argument("--init", default="", help="start from this model file's weights (same architecture)")
    t.add_argument("--resume", action="store_true", help="continue from OUTPUT/checkpoint.pt")
    t.add_argument("--batch", type=int, default=0, help="images per step (0 = the config's batch_size)")
    t.add_argument("--lr", type=float, default=0, help="first learning rate (0 = the config's)")
    t.add_argument("--workers", type=int, default=-1, help="data workers (-1 = CPUs - 1)")
    t.add_argument("--device", default="", help="cuda, cpu, ... (default: cuda when there is one)")
    t.add_argument("--seed", type=int, default=1)
    t.add_argument("--fp32", action="store_true", help="no bf16 autocast on CUDA")
    t.add_argument("--bf16", action="store_true", help="bf16 autocast and channels-last on any device "
                   "(the default on CUDA)")
    t.add_argument("--fp32-export", action="store_true", help="model file in fp32 (default fp16, as shipped)")
    t.add_argument("--log-seconds", type=float, default=20.0)
    t.add_argument("--checkpoint-minutes", type=float, default=2.0)
    p = sub.add_parser("predict", help="dense depth of one frame with this script's fills and network")
    p.add_argument("model")
    p.add_argument("--rgb", required=True)
    p.add_argument("--sparse", required=True, help="16-bit PNG, 0 = no sample")
    p.add_argument("--sparse-scale", type=float, default=1000.0, help="--sparse units per metre")
    p.add_argument("-o", "--output", required=True, help="16-bit PNG, mm")
    i = sub.add_parser("inspect", help="what a pack holds, and what draws from it look like")
    i.add_argument("pack")
    i.add_argument("--draws", type=int, default=0, help="print this many training draws")
    i.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    try:
        {"train": train, "predict": predict, "inspect": inspect}[args.command](args)
    except (ValueError, OSError) as e:
        sys.exit("train_gpu.py: %s" % e)


if __name__ == "__main__":
    main()
