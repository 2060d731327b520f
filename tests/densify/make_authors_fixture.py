#!/usr/bin/python3
"""Writes the fixture of network_test's authors'-weights test into OUT_DIR:
for each case an authors'-layout model with random weights and BN statistics
is converted with scripts/convert_authors_model.py (case 0 through a pickled
.pth.tar {'model': nn.Module, 'args': ...}, f32; the others through state_dict
.pth files with --fp16, their weights rounded to f16 beforehand), and one input with its output is saved as raw little-endian float32.
cases.txt lists: name encoder_layers decoder modality first_layer H W.
Usage: make_authors_fixture.py SOURCE_DIR OUT_DIR
"""
import argparse
import os
import subprocess
import sys

import torch

CASES = [  # layers, decoder, modality, first_layer, H, W
    (18, "upproj", "rgbd", "conv", 48, 64),
    (50, "deconv3", "d", "conv", 40, 56),
    (18, "upconv", "rgb", "conv", 36, 44),  # ResNet-34 = 18 with more blocks: not worth 10 s
    (18, "deconv2", "rgbd", "depthwise", 33, 47),
]
CHANNELS = {"rgbd": 4, "rgb": 3, "d": 1}


def main():
    source_dir, out_dir = sys.argv[1], sys.argv[2]
    here = os.path.join(source_dir, "tests", "densify")
    sys.path.insert(0, here)
    import authors_models

    torch.set_num_threads(1)
    converter = os.path.join(source_dir, "scripts", "convert_authors_model.py")
    env = dict(os.environ, PYTHONPATH=here + os.pathsep + os.environ.get("PYTHONPATH", ""))
    manifest = []
    for i, (layers, decoder, modality, first, h, w) in enumerate(CASES):
        g = torch.Generator().manual_seed(1234 + i)
        model = authors_models.ResNet(layers, decoder, (h, w), CHANNELS[modality], first)
        authors_models.randomise(model, g)
        model.eval()
        x = torch.randn(1, CHANNELS[modality], h, w, generator=g)
        if modality != "rgb":  # sparse depth channel: mostly zeros, a few metres
            mask = torch.rand(1, 1, h, w, generator=g) < 0.05
            x[:, -1:] = torch.where(mask, 0.5 + 4 * torch.rand(1, 1, h, w, generator=g), torch.zeros(1))
        fp16 = i > 0  # keeps the temp files small; weights pre-rounded so the output matches
        with torch.no_grad():
            # Outputs of a few metres, like a trained model, so 1e-4 stays meaningful.
            model.conv3.weight.mul_(3.0 / model(x).abs().max())
            if fp16:
                for t in list(model.parameters()) + list(model.buffers()):
                    if t.is_floating_point():
                        t.copy_(t.half().float())
            y = model(x)
        name = "case%d" % i
        if i == 0:
            src = os.path.join(out_dir, name + ".pth.tar")
            args = argparse.Namespace(arch="resnet%d" % layers, decoder=decoder, modality=modality)
            torch.save({"model": model, "args": args, "epoch": 0}, src)
            flags = []
        else:
            src = os.path.join(out_dir, name + ".pth")
            torch.save(model.state_dict(), src)
            flags = ["--encoder-layers", str(layers), "--decoder", decoder]
        flags += ["--input-size", str(h), str(w)] + (["--fp16"] if fp16 else [])
        subprocess.run([sys.executable, converter, src, os.path.join(out_dir, name + ".s2dm")] + flags,
                       env=env, check=True, stdout=subprocess.DEVNULL)
        os.remove(src)
        x.numpy().astype("<f4").tofile(os.path.join(out_dir, name + "_input.bin"))
        y.numpy().astype("<f4").tofile(os.path.join(out_dir, name + "_output.bin"))
        manifest.append("%s %d %s %s %s %d %d" % (name, layers, decoder, modality, first, h, w))
    with open(os.path.join(out_dir, "cases.txt"), "w") as f:
        f.write("\n".join(manifest) + "\n")


if __name__ == "__main__":
    main()
