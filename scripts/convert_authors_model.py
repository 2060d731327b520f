#!/usr/bin/python3
"""Converts a Sparse-to-Dense PyTorch model into an s2d model file (*.s2dm).

Input: the authors' checkpoint (fangchangma/sparse-to-dense.pytorch,
`model_best.pth.tar`; checkpoint['model'] is a pickled nn.Module, so their code
must be importable: PYTHONPATH=/path/to/sparse-to-dense.pytorch), or any
state_dict (.pth) that uses the same names (conv1, bn1, layer1..4, conv2, bn2,
decoder.layer1..4.*, conv3). Architecture is read from the weights
(encoder depth, decoder, modality, depthwise first layer); flags override
what cannot be inferred and are checked against what can.

Preprocessing defaults follow the authors' NYU data loader: resize to height
240, centre crop 228x304, RGB / 255 with NO mean/std normalisation
(rgb_mean 0, rgb_std 1), depth in metres (depth_scale 1).

Run with Debian's python: /usr/bin/python3 scripts/convert_authors_model.py IN OUT
"""
import argparse
import os
import re
import sys

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import s2d_model_file  # noqa: E402

DECODER_KEYS = [
    ("upproj", "decoder.layer1.upper_branch.conv1.weight"),
    ("deconv2", "decoder.layer1.deconv2.weight"),
    ("deconv3", "decoder.layer1.deconv3.weight"),
    ("upconv", "decoder.layer1.conv.weight"),
]
MODALITY_BY_CHANNELS = {4: "rgbd", 3: "rgb", 1: "d"}


def fail(msg):
    sys.exit("convert_authors_model: " + msg)


def load_state_dict(path):
    """Returns (state_dict, authors' args or None)."""
    try:
        ckpt = torch.load(path, map_location="cpu")
    except (ModuleNotFoundError, AttributeError) as e:
        fail("%s: cannot unpickle (%s); the authors' checkpoints pickle their model "
             "classes: put their code on PYTHONPATH" % (path, e))
    args = None
    if isinstance(ckpt, dict) and "model" in ckpt:
        args = ckpt.get("args")
        ckpt = ckpt["model"]
    elif isinstance(ckpt, dict) and "state_dict" in ckpt:
        args = ckpt.get("args")
        ckpt = ckpt["state_dict"]
    if isinstance(ckpt, torch.nn.Module):
        ckpt = ckpt.state_dict()
    if not isinstance(ckpt, dict) or not all(torch.is_tensor(v) for v in ckpt.values()):
        fail("%s: neither a checkpoint with 'model' / 'state_dict' nor a state_dict" % path)
    sd = {}
    for k, v in ckpt.items():
        k = k[len("module."):] if k.startswith("module.") else k  # DataParallel
        if k.endswith("num_batches_tracked") or ".unpool." in k:
            continue
        sd[k] = v.detach().float().cpu()
    return sd, args


def infer_architecture(sd):
    arch = {}
    if "layer1.0.conv3.weight" in sd:
        arch["encoder_layers"] = 50
    else:
        blocks = {int(m.group(1)) for k in sd for m in [re.match(r"layer3\.(\d+)\.", k)] if m}
        if not blocks:
            fail("no layer3.* weights: not a ResNet-based Sparse-to-Dense model")
        arch["encoder_layers"] = 18 if max(blocks) + 1 == 2 else 34
    for name, key in DECODER_KEYS:
        if key in sd:
            arch["decoder"] = name
    if "decoder" not in arch:
        fail("cannot tell the decoder: none of %s" % ", ".join(k for _, k in DECODER_KEYS))
    if "conv1.depthwise.weight" in sd:
        arch["first_layer"] = "depthwise"
        channels = sd["conv1.depthwise.weight"].shape[0]
    elif "conv1.weight" in sd:
        channels = sd["conv1.weight"].shape[1]
    else:
        fail("no conv1.weight")
    if channels not in MODALITY_BY_CHANNELS:
        fail("conv1 takes %d channels; expected 1 (d), 3 (rgb) or 4 (rgbd)" % channels)
    arch["modality"] = MODALITY_BY_CHANNELS[channels]
    return arch


def floats(text):
    return [float(x) for x in text.split(",")]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", help="authors' .pth.tar or a state_dict .pth")
    p.add_argument("output", help="s2d model file to write (*.s2dm)")
    p.add_argument("--encoder-layers", type=int, choices=[18, 34, 50])
    p.add_argument("--decoder", choices=["deconv2", "deconv3", "upconv", "upproj"])
    p.add_argument("--modality", choices=["rgb", "rgbd", "d"])
    p.add_argument("--first-layer", choices=["conv", "depthwise", "chandrop"],
                   help="chandrop has no weights of its own, so it must be given")
    p.add_argument("--input-size", type=int, nargs=2, metavar=("H", "W"), default=[228, 304])
    p.add_argument("--output-size", type=int, nargs=2, metavar=("H", "W"),
                   help="default: the input size")
    p.add_argument("--resize-height", type=int, default=240)
    p.add_argument("--rgb-mean", type=floats, default=[0.0, 0.0, 0.0])
    p.add_argument("--rgb-std", type=floats, default=[1.0, 1.0, 1.0])
    p.add_argument("--depth-scale", type=float, default=1.0, help="network units per metre")
    p.add_argument("--fp16", action="store_true", help="store weights as float16 (half the size)")
    p.add_argument("--notes", default="", help="free text stored in the file")
    a = p.parse_args(argv)

    sd, authors_args = load_state_dict(a.input)
    arch = infer_architecture(sd)
    arch.setdefault("first_layer", "conv")
    if authors_args is not None:  # the authors' argparse Namespace
        m = re.match(r"resnet(\d+)", str(getattr(authors_args, "arch", "")))
        for key, value in (("encoder_layers", int(m.group(1)) if m else None),
                           ("decoder", getattr(authors_args, "decoder", None)),
                           ("modality", getattr(authors_args, "modality", None))):
            if value is not None and value != arch[key]:
                fail("checkpoint args say %s=%s but the weights are %s=%s" % (key, value, key, arch[key]))
    for key in ("encoder_layers", "decoder", "modality", "first_layer"):
        given = getattr(a, key)
        if given is None:
            continue
        if key == "first_layer" and {given, arch[key]} <= {"conv", "chandrop"}:
            arch[key] = given  # same weights; only the flag tells them apart
        elif given != arch[key]:
            fail("--%s %s, but the weights are %s=%s" % (key.replace("_", "-"), given, key, arch[key]))

    spec = dict(arch)
    spec["input_height"], spec["input_width"] = a.input_size
    spec["output_height"], spec["output_width"] = a.output_size or a.input_size
    spec["resize_height"] = a.resize_height
    spec["rgb_mean"], spec["rgb_std"] = a.rgb_mean, a.rgb_std
    spec["depth_scale"] = a.depth_scale
    notes = a.notes or "converted from %s by scripts/convert_authors_model.py" % os.path.basename(a.input)
    s2d_model_file.write(a.output, spec, [(k, v.numpy()) for k, v in sd.items()], fp16=a.fp16, notes=notes)
    print("%s: %d tensors, %s" % (a.output, len(sd), ", ".join("%s=%s" % kv for kv in sorted(arch.items()))))


if __name__ == "__main__":
    main()
