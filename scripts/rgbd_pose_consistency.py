#!/usr/bin/env python3
"""Which focal lengths make a sequence's ground-truth poses agree with its images.

For a frame-%06d sequence (7-Scenes layout: frame-N.color.{png,jpg},
frame-N.depth.png in millimetres, frame-N.pose.txt camera-to-world 4x4 of the
depth camera, camera-intrinsics.txt), two checks over pairs of frames GAP
apart:

1. Depth against poses: frame i's depth, lifted with focal length f, moved by
   the ground-truth relative pose and projected into frame i + GAP, is
   compared with that frame's depth (mean |difference| of the pixels within
   10 cm). Poses made by KinectFusion from these depth images agree best at
   the focal length KinectFusion used.
2. Colour against poses: ORB matches between the two colour images; each
   match is lifted with frame i's depth registered into a colour camera of
   focal length f (the depth camera's intrinsics from the file, the colour
   camera at --baseline along its x, principal point --colour-centre), moved
   by the ground truth and projected into frame i + GAP; the distance to its
   match (median over matches within 30 px) is smallest near the colour
   camera's true focal length, if the poses are right.

3. With --fit: the colour camera's focal lengths fx, fy (with --fit-centre
   also cx, cy, with --fit-distortion also k1, k2) that move those matches
   onto each other best under the ground truth (robust least squares over all
   pairs, the depth registered with the fitted camera, twice), and the same
   fit on the even and the odd pairs alone, as its spread. The principal
   point and the distortion trade against the rotation of each pair and the
   focal length: free them only with many pairs (--every 10), and compare
   the halves.

4. With --pnp FX,FY,CX,CY (this check alone): each frame's ORB matches
   lifted with its own depth in that colour camera (registered as above, or
   as given where the sequence's depth is registered: an intrinsics.K.txt
   instead of camera-intrinsics.txt), frame i + GAP's pose by PnP RANSAC and
   refinement, and that rotation against the ground truth's: the median angle
   ratio and the per-axis slopes (x, y, roll). At the right calibration and
   with poses that agree with the images they are 1; a focal length too long
   makes them smaller. A VO that follows the images reads about the same gain.

A diagnostic, not a calibration: the spread of the per-pair best values (and
of the halves' fits) says how much to trust it. Usage:
  /usr/bin/python3 scripts/rgbd_pose_consistency.py SEQUENCE [--gap 15] [--every 20]
      [--baseline 0.03] [--colour-centre 322,238] [--fit [--fit-centre] [--fit-distortion]]
      [--pnp FX,FY,CX,CY]
"""
import argparse
import glob
import os

import cv2
import numpy as np
from scipy.optimize import least_squares

DEPTH_FOCALS = [500, 525, 545, 565, 585, 605, 625]
COLOUR_FOCALS = [450, 475, 500, 526.5, 550, 585]


def read_intrinsics(sequence):
    k = np.loadtxt(os.path.join(sequence, "camera-intrinsics.txt"))
    return k[0, 0], k[1, 1], k[0, 2], k[1, 2]


def has_registered_depth(sequence):
    """True for a sequence whose depth is registered to colour (intrinsics.K.txt),
    False for the 7-Scenes layout (camera-intrinsics.txt: the depth camera's)."""
    return os.path.exists(os.path.join(sequence, "intrinsics.K.txt"))


def read_depth_m(stem):
    depth = cv2.imread(stem + ".depth.png", cv2.IMREAD_UNCHANGED)
    if depth is None:
        raise SystemExit(f"{stem}.depth.png: cannot read the depth image")
    depth = depth.astype(np.float64)
    depth[(depth == 0) | (depth == 65535)] = 0
    return depth / 1000.0


def read_grey(stem):
    path = next((p for p in (stem + ".color.png", stem + ".color.jpg") if os.path.exists(p)), None)
    grey = cv2.imread(path, cv2.IMREAD_GRAYSCALE) if path else None
    if grey is None:
        raise SystemExit(f"{stem}: cannot read the colour image")
    return grey


def orb_matches(orb, matcher, grey_a, grey_b):
    """Pixels (n x 2 each) of the cross-checked ORB matches of two images, or
    None when either has no keypoints."""
    keys_a, desc_a = orb.detectAndCompute(grey_a, None)
    keys_b, desc_b = orb.detectAndCompute(grey_b, None)
    if desc_a is None or desc_b is None:
        return None
    matches = matcher.match(desc_a, desc_b)
    pa = np.array([keys_a[m.queryIdx].pt for m in matches]).reshape(-1, 2)
    pb = np.array([keys_b[m.trainIdx].pt for m in matches]).reshape(-1, 2)
    return pa, pb


def read_pose(stem):
    pose = np.loadtxt(stem + ".pose.txt")
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise SystemExit(f"{stem}.pose.txt: not a finite 4x4 matrix")
    return pose


def lift(u, v, z, f, cx, cy):
    return np.stack([(u - cx) * z / f, (v - cy) * z / f, z])


def project(points, f, cx, cy):
    return f * points[0] / points[2] + cx, f * points[1] / points[2] + cy


def depth_residual_mm(depth_a, depth_b, b_from_a, f, cx, cy):
    """Mean |depth_b - depth_a moved into b| over pixels that land and agree within 10 cm."""
    v, u = np.nonzero(depth_a > 0)
    points = b_from_a[:3, :3] @ lift(u, v, depth_a[v, u], f, cx, cy) + b_from_a[:3, 3:]
    pu, pv = project(points, f, cx, cy)
    pu, pv = np.round(pu).astype(int), np.round(pv).astype(int)
    h, w = depth_b.shape
    inside = (points[2] > 0.1) & (pu >= 0) & (pu < w) & (pv >= 0) & (pv < h)
    measured = depth_b[pv[inside], pu[inside]]
    difference = measured - points[2][inside]
    difference = difference[(measured > 0) & (np.abs(difference) < 0.10)]
    return 1000 * np.mean(np.abs(difference)) if len(difference) else np.nan


def register(depth, depth_intrinsics, baseline, f, cx, cy):
    """Depth image seen from a colour camera at +baseline along x with focal f (nearest wins)."""
    fd, _, cxd, cyd = depth_intrinsics
    v, u = np.nonzero(depth > 0)
    points = lift(u, v, depth[v, u], fd, cxd, cyd)
    points[0] -= baseline
    pu, pv = project(points, f, cx, cy)
    pu, pv = np.round(pu).astype(int), np.round(pv).astype(int)
    h, w = depth.shape
    inside = (points[2] > 0) & (pu >= 0) & (pu < w) & (pv >= 0) & (pv < h)
    out = np.full(depth.shape, np.inf)
    np.minimum.at(out, (pv[inside], pu[inside]), points[2][inside])
    out[np.isinf(out)] = 0
    return out


def transfer_residuals(camera, pairs):
    """Pixel offsets of each match after lifting, moving by the pose and projecting."""
    fx, fy, cx, cy, k1, k2 = camera
    k = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
    distortion = np.array([k1, k2, 0, 0])
    out = []
    for b_from_a, pa, pb, z in pairs:
        rays = cv2.undistortPoints(pa.reshape(-1, 1, 2), k, distortion).reshape(-1, 2)
        points = b_from_a[:3, :3] @ np.stack([rays[:, 0] * z, rays[:, 1] * z, z]) + b_from_a[:3, 3:]
        projected, _ = cv2.projectPoints(points.T, np.zeros(3), np.zeros(3), k, distortion)
        out.append((projected.reshape(-1, 2) - pb).ravel())
    return np.concatenate(out)


def fit_colour_camera(matches, intrinsics, baseline, start, free):
    """Robust fit of the first `free` of (fx, fy, cx, cy, k1, k2), the rest held at `start`;
    the depth is re-registered with each estimate."""
    camera = np.array(start, dtype=np.float64)
    for _ in range(2):
        pairs = []
        for b_from_a, depth_a, pa, pb in matches:
            depth = register(depth_a, intrinsics, baseline, 0.5 * (camera[0] + camera[1]),
                             camera[2], camera[3])
            z = one_surface_depth(depth, pa)
            has = z > 0
            pairs.append((b_from_a, pa[has], pb[has], z[has]))
        held = camera[len(free):].copy()

        def residuals(x):
            return transfer_residuals(np.r_[x, held], pairs)

        fit = least_squares(residuals, camera[:len(free)], loss="soft_l1", f_scale=2.0,
                            diff_step=1e-4)
        camera[:len(free)] = fit.x
    return camera, np.median(np.abs(fit.fun))


def one_surface_depth(depth, pixels, holes_are_edges=True):
    """Depth at each pixel, 0 where its 5x5 window holds another surface (more
    than 3 % nearer or farther): a few pixels of registration error there would
    give a match another surface's depth. A hole in the window counts as an edge
    (registration leaves them behind occluding edges) unless holes_are_edges is
    False (a sensor whose depth is a sparse pattern of dots)."""
    depth = depth.astype(np.float32)
    window = np.ones((5, 5), np.uint8)
    nearest = cv2.erode(depth if holes_are_edges else
                        np.where(depth > 0, depth, np.inf).astype(np.float32), window)
    farthest = cv2.dilate(depth, window)
    rows = np.round(pixels[:, 1]).astype(int).clip(0, depth.shape[0] - 1)
    cols = np.round(pixels[:, 0]).astype(int).clip(0, depth.shape[1] - 1)
    z = depth[rows, cols].astype(np.float64)
    step = farthest[rows, cols] - nearest[rows, cols]
    keep = (z > 0) & (nearest[rows, cols] > 0) & (step < 0.03 * z)
    return np.where(keep, z, 0.0)


def pnp_rotation_gain(args, stems, colour_camera):
    """Check 4: PnP poses from each frame's own depth against the ground truth's rotations."""
    fx, fy, cx, cy = colour_camera
    k = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
    registered = has_registered_depth(args.sequence)
    depth_intrinsics = None if registered else read_intrinsics(args.sequence)
    rig = np.eye(4)
    if not registered:
        rig[0, 3] = args.baseline
    orb = cv2.ORB_create(1500)
    matcher = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True)
    estimated, truth = [], []
    for i in range(0, len(stems) - args.gap, args.every):
        a, b = stems[i], stems[i + args.gap]
        grey_a, grey_b = read_grey(a), read_grey(b)
        if np.array_equal(grey_a, grey_b):
            continue  # a stalled capture repeats its image
        depth = read_depth_m(a)
        if not registered:
            depth = register(depth, depth_intrinsics, args.baseline, 0.5 * (fx + fy), cx, cy)
        matched = orb_matches(orb, matcher, grey_a, grey_b)
        if matched is None:
            continue
        pa, pb = matched
        # Depth registered as shipped may be a sensor's dot pattern (box_sequence):
        # its holes are not edges.
        z = one_surface_depth(depth, pa, holes_are_edges=not registered)
        has = z > 0
        if has.sum() < 30:
            continue
        points = np.stack([(pa[has, 0] - cx) * z[has] / fx, (pa[has, 1] - cy) * z[has] / fy,
                           z[has]], axis=1)
        ok, rvec, tvec, inliers = cv2.solvePnPRansac(points, pb[has], k, None,
                                                     iterationsCount=500, reprojectionError=2.0,
                                                     flags=cv2.SOLVEPNP_EPNP)
        if not ok or inliers is None or len(inliers) < 20:
            continue
        rvec, tvec = cv2.solvePnPRefineLM(points[inliers[:, 0]], pb[has][inliers[:, 0]], k, None,
                                          rvec, tvec)
        b_from_a = np.linalg.inv(read_pose(b) @ rig) @ (read_pose(a) @ rig)
        estimated.append(np.degrees(rvec.ravel()))
        truth.append(np.degrees(cv2.Rodrigues(b_from_a[:3, :3])[0].ravel()))
    estimated, truth = np.array(estimated).reshape(-1, 3), np.array(truth).reshape(-1, 3)
    turned = np.linalg.norm(truth, axis=1) > 1.0  # the ratio of small angles is noise
    if turned.sum() < 2:
        raise SystemExit(f"{args.sequence}: {turned.sum()} pairs with a pose and a turn over "
                         "1 degree, --pnp needs 2")
    ratio = np.median(np.linalg.norm(estimated[turned], axis=1) /
                      np.linalg.norm(truth[turned], axis=1))
    slopes = np.sum(estimated * truth, axis=0) / np.sum(truth * truth, axis=0)
    layout = "its depth registered as given" if registered else (
        f"its depth registered at +{args.baseline:g} m")
    print(f"4. two-frame PnP on each frame, {layout}, colour camera "
          f"{fx:g},{fy:g},{cx:g},{cy:g}, {len(truth)} pairs {args.gap} frames apart:")
    print(f"   rotation against the ground truth: median angle ratio {ratio:.3f} "
          f"({turned.sum()} pairs turning over 1 degree)")
    print(f"   per-axis slope x / y / roll: {slopes[0]:.3f} / {slopes[1]:.3f} / {slopes[2]:.3f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sequence")
    parser.add_argument("--gap", type=int, default=15, help="frames between the two of a pair")
    parser.add_argument("--every", type=int, default=20, help="frames between pairs")
    parser.add_argument("--baseline", type=float, default=0.03,
                        help="colour camera along the depth camera's x, metres")
    parser.add_argument("--colour-centre", default="322,238", help="colour principal point")
    parser.add_argument("--fit", action="store_true",
                        help="also fit the colour camera to the matches under the ground truth")
    parser.add_argument("--fit-centre", action="store_true", help="with --fit: also cx, cy")
    parser.add_argument("--fit-distortion", action="store_true",
                        help="with --fit: also cx, cy, k1, k2")
    parser.add_argument("--pnp", metavar="FX,FY,CX,CY",
                        help="only check 4: two-frame PnP rotations in this colour camera")
    args = parser.parse_args()
    stems = sorted(p[: -len(".depth.png")] for p in glob.glob(os.path.join(args.sequence,
                                                                           "frame-*.depth.png")))
    if len(stems) <= args.gap:
        raise SystemExit(f"{args.sequence}: {len(stems)} frame-*.depth.png, need more than --gap")
    if args.pnp:
        try:
            colour_camera = [float(x) for x in args.pnp.split(",")]
        except ValueError:
            colour_camera = []
        if len(colour_camera) != 4 or min(colour_camera) <= 0:
            raise SystemExit(f"--pnp {args.pnp}: expected four positive numbers fx,fy,cx,cy")
        pnp_rotation_gain(args, stems, colour_camera)
        return
    intrinsics = read_intrinsics(args.sequence)
    fd, _, cxd, cyd = intrinsics
    cx, cy = (float(x) for x in args.colour_centre.split(","))
    rig = np.eye(4)
    rig[0, 3] = args.baseline  # colour camera in the depth camera's frame
    orb = cv2.ORB_create(1500)
    matcher = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True)
    depth_rows, colour_rows = [], []
    fit_matches = []  # (colour b_from_a, depth of a, matched pixels in a and b)
    for i in range(0, len(stems) - args.gap, args.every):
        a, b = stems[i], stems[i + args.gap]
        pose_a, pose_b = read_pose(a), read_pose(b)
        depth_a, depth_b = read_depth_m(a), read_depth_m(b)
        b_from_a = np.linalg.inv(pose_b) @ pose_a
        depth_rows.append([depth_residual_mm(depth_a, depth_b, b_from_a, f, cxd, cyd)
                           for f in DEPTH_FOCALS])
        grey_a, grey_b = read_grey(a), read_grey(b)
        matched = orb_matches(orb, matcher, grey_a, grey_b)
        if matched is None:
            continue
        pa, pb = matched
        colour_b_from_a = np.linalg.inv(pose_b @ rig) @ (pose_a @ rig)
        if args.fit and len(pa) >= 8:
            # Fundamental-matrix RANSAC, so that the fit sees no mismatches.
            _, inliers = cv2.findFundamentalMat(pa, pb, cv2.FM_RANSAC, 1.5, 0.999)
            if inliers is not None:
                keep = inliers.ravel() > 0
                fit_matches.append((colour_b_from_a, depth_a, pa[keep], pb[keep]))
        row = []
        for f in COLOUR_FOCALS:
            depth = register(depth_a, intrinsics, args.baseline, f, cx, cy)
            z = depth[np.round(pa[:, 1]).astype(int).clip(0, depth.shape[0] - 1),
                      np.round(pa[:, 0]).astype(int).clip(0, depth.shape[1] - 1)]
            has = z > 0
            points = colour_b_from_a[:3, :3] @ lift(pa[has, 0], pa[has, 1], z[has], f, cx, cy)
            points += colour_b_from_a[:3, 3:]
            pu, pv = project(points, f, cx, cy)
            error = np.hypot(pu - pb[has, 0], pv - pb[has, 1])
            error = error[error < 30]
            row.append(np.median(error) if len(error) else np.nan)
        colour_rows.append(row)
    depth_rows, colour_rows = np.array(depth_rows), np.array(colour_rows)
    print(f"{args.sequence}: {len(depth_rows)} pairs {args.gap} frames apart")
    print("1. depth moved by the poses, mean |difference| (mm), median over pairs:")
    print("   focal " + " ".join(f"{f:7.1f}" for f in DEPTH_FOCALS))
    print("   mm    " + " ".join(f"{x:7.2f}" for x in np.nanmedian(depth_rows, axis=0)))
    best = np.array(DEPTH_FOCALS)[np.nanargmin(depth_rows, axis=1)]
    print(f"   best per pair: {np.min(best)}-{np.max(best)} px (median {np.median(best):.0f})")
    print(f"2. ORB matches moved by the poses (depth camera {fd:g} px at {cxd:g},{cyd:g}; colour "
          f"camera at +{args.baseline:g} m, centre {cx:g},{cy:g}), median distance (px):")
    print("   focal " + " ".join(f"{f:7.1f}" for f in COLOUR_FOCALS))
    print("   px    " + " ".join(f"{x:7.2f}" for x in np.nanmedian(colour_rows, axis=0)))
    best = np.array(COLOUR_FOCALS)[np.nanargmin(colour_rows, axis=1)]
    print(f"   best per pair: {np.min(best):g}-{np.max(best):g} px (median {np.median(best):g})")
    if not args.fit:
        return
    if len(fit_matches) < 2:
        raise SystemExit(f"{args.sequence}: {len(fit_matches)} pairs with matches, --fit needs 2")
    start = [526.5, 526.5, cx, cy, 0, 0]
    free = "fx fy cx cy k1 k2" if args.fit_distortion else (
        "fx fy cx cy" if args.fit_centre else "fx fy")
    free = free.split()
    print(f"3. the colour camera fitted to the matches of {len(fit_matches)} pairs under the "
          f"ground truth ({' '.join(free)} free): fx fy cx cy k1 k2, median |residual| (px)")
    for name, subset in (("all pairs", fit_matches), ("even pairs", fit_matches[0::2]),
                         ("odd pairs", fit_matches[1::2])):
        camera, residual = fit_colour_camera(subset, intrinsics, args.baseline, start, free)
        print(f"   {name:10s} " + " ".join(f"{x:7.1f}" for x in camera[:4]) +
              " ".join(f" {x:6.3f}" for x in camera[4:]) + f"   {residual:.2f}")


if __name__ == "__main__":
    main()
