#!/usr/bin/env python3
"""How a sequence's depth images line up with its colour images.

For a frame-%06d sequence (7-Scenes layout: frame-N.color.{png,jpg},
frame-N.depth.png in millimetres, camera-intrinsics.txt or intrinsics.K.txt), moves each depth
image's discontinuities onto the colour image's Canny edges and reports the
warp with the smallest mean distance (a chamfer fit):

    u_colour = s * (u_depth - cx) + cx + du - s * fx * b / z
    v_colour = s * (v_depth - cy) + cy + dv

s is the ratio of the colour camera's focal length to the depth camera's, b
the colour camera's position along the depth camera's x axis (metres, its
parallax falls with the depth z), du, dv a principal-point difference.
Registered depth gives s = 1, b = 0. The last line gives the fit as s2d's
--camera and --register-depth options (docs/datasets.md). Only a diagnostic: where colour edges
are everywhere (dense texture) or the depth has few discontinuities, the
distances barely change with the warp; the script then says that the
per-frame fits disagree and the fit is not to be trusted.

Usage: /usr/bin/python3 scripts/rgbd_edge_alignment.py SEQUENCE [--step 20]
"""
import argparse
import glob
import os

import cv2
import numpy as np

MAX_DISTANCE_PX = 10  # distances are clipped: an edge with no partner costs this much


def load_frame(sequence, stem):
    colour_path = next(p for p in (stem + ".color.png", stem + ".color.jpg") if os.path.exists(p))
    grey = cv2.imread(colour_path, cv2.IMREAD_GRAYSCALE)
    depth = cv2.imread(stem + ".depth.png", cv2.IMREAD_UNCHANGED)
    if grey is None or depth is None:
        raise SystemExit(f"{stem}: cannot read the colour or depth image")
    return grey, depth.astype(np.float64)


def depth_edges(depth_mm):
    """Pixels where depth jumps by more than 8 % to a neighbour, with the nearer depth (m)."""
    d = np.where((depth_mm > 0) & (depth_mm < 65535), depth_mm, np.nan)
    edge = np.zeros(d.shape, bool)
    with np.errstate(invalid="ignore"):
        edge[:, 1:] |= np.nan_to_num(np.abs(np.diff(d, axis=1)) / d[:, 1:]) > 0.08
        edge[1:, :] |= np.nan_to_num(np.abs(np.diff(d, axis=0)) / d[1:, :]) > 0.08
    nearer = cv2.erode(np.nan_to_num(d, nan=1e6).astype(np.float32), np.ones((3, 3), np.uint8))
    ys, xs = np.nonzero(edge)
    z = nearer[ys, xs] / 1000.0
    keep = z < 10
    return xs[keep], ys[keep], z[keep]


def colour_edge_distance(grey):
    edges = cv2.Canny(cv2.GaussianBlur(grey, (5, 5), 1.2), 30, 90)
    distance = cv2.distanceTransform((edges == 0).astype(np.uint8), cv2.DIST_L2, 3)
    return np.minimum(distance, MAX_DISTANCE_PX)


def mean_distance(frames, k, s, b, du, dv):
    fx, cx, cy = k[0, 0], k[0, 2], k[1, 2]
    total = 0.0
    for xs, ys, z, distance in frames:
        u = np.round((xs - cx) * s + cx + du - s * fx * b / z).astype(int)
        v = np.round((ys - cy) * s + cy + dv).astype(int)
        inside = (u >= 0) & (u < distance.shape[1]) & (v >= 0) & (v < distance.shape[0])
        total += distance[v[inside], u[inside]].mean() if inside.any() else MAX_DISTANCE_PX
    return total / len(frames)


def fit(frames, k, scales, baselines, shifts):
    best = None
    for s in scales:
        for b in baselines:
            for du in shifts:
                for dv in shifts:
                    d = mean_distance(frames, k, s, b, du, dv)
                    if best is None or d < best[0]:
                        best = (d, s, b, du, dv)
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sequence")
    parser.add_argument("--step", type=int, default=20, help="use every N-th frame")
    args = parser.parse_args()
    k_files = [os.path.join(args.sequence, n) for n in ("camera-intrinsics.txt", "intrinsics.K.txt")]
    k_file = next((p for p in k_files if os.path.exists(p)), None)
    if k_file is None:
        raise SystemExit(f"{args.sequence}: no camera-intrinsics.txt or intrinsics.K.txt")
    k = np.loadtxt(k_file)
    stems = sorted(p[: -len(".depth.png")] for p in glob.glob(os.path.join(args.sequence, "frame-*.depth.png")))
    if not stems:
        raise SystemExit(f"{args.sequence}: no frame-N.depth.png")
    frames = []
    for stem in stems[:: args.step]:
        grey, depth = load_frame(args.sequence, stem)
        xs, ys, z = depth_edges(depth)
        frames.append((xs, ys, z, colour_edge_distance(grey)))
    print(f"{args.sequence}: {len(frames)} frames, {sum(len(f[0]) for f in frames)} depth-edge pixels, "
          f"depth camera fx {k[0, 0]:g}, centre ({k[0, 2]:g}, {k[1, 2]:g})")
    print(f"as given (registered): mean edge distance {mean_distance(frames, k, 1, 0, 0, 0):.3f} px")
    per_frame = [fit([f], k, np.arange(0.80, 1.201, 0.01), [0.0], range(-24, 25, 2))[1] for f in frames]
    print("scale fitted per frame (no baseline): " + " ".join(f"{s:.2f}" for s in per_frame))
    q1, median, q3 = np.percentile(per_frame, [25, 50, 75])
    at_limit = sum(1 for s in per_frame if s < 0.805 or s > 1.195)
    trusted = q3 - q1 <= 0.02 and at_limit <= len(per_frame) // 10
    print(f"per-frame scales: median {median:.3f}, quartiles {q1:.3f}-{q3:.3f}, {at_limit} at the search's "
          f"limit: " + ("they agree, the fit below can be trusted" if trusted else
                        "they disagree, do NOT trust the fit below (too few or ambiguous edges)"))
    coarse = fit(frames, k, np.arange(0.80, 1.201, 0.01), [0.0], range(-24, 25, 2))
    s0 = coarse[1]
    d, s, b, du, dv = fit(frames, k, np.arange(s0 - 0.02, s0 + 0.021, 0.005),
                          np.arange(-0.06, 0.0601, 0.01), range(-16, 17, 2))
    print(f"fitted: mean edge distance {d:.3f} px at scale {s:.3f}, colour camera {b:+.3f} m along "
          f"the depth camera's x, principal-point shift ({du:+d}, {dv:+d}) px")
    print(f"=> colour intrinsics about fx = fy = {s * k[0, 0]:.1f}, cx = {k[0, 2] + du:g}, "
          f"cy = {k[1, 2] + dv:g}, if the depth camera's are right")
    print(f"s2d options: --camera {s * k[0, 0]:g},{s * k[1, 1]:g},{k[0, 2] + du:g},{k[1, 2] + dv:g} "
          f"--register-depth {k[0, 0]:g},{k[1, 1]:g},{k[0, 2]:g},{k[1, 2]:g},{b:g},0,0")


if __name__ == "__main__":
    main()
