#!/usr/bin/env bash
# Manual check (not part of ctest): a map.ply written by `s2d densemap`, binary
# and ASCII, opens headless in CloudCompare and MeshLab, and what they write back
# has our point count, coordinates and colours.
#
# Needs (not in scripts/setup.sh, they are only for this check):
#   apt-get install -y --no-install-recommends cloudcompare meshlab xvfb xauth
# Usage: BUILD_DIR=build bash scripts/check_ply_viewers.sh [work_dir]
set -euo pipefail
cd "$(dirname "$0")/.."
S2D="${BUILD_DIR:-build}/apps/s2d"
WORK="${1:-/tmp/s2d_ply_viewers}"
for tool in "$S2D" CloudCompare meshlabserver xvfb-run /usr/bin/python3; do
  command -v "$tool" >/dev/null || { echo "missing: $tool" >&2; exit 1; }
done
mkdir -p "$WORK"

# A short synthetic sequence and its map, once binary and once ASCII.
[ -f "$WORK/seq/rgb.txt" ] || "$S2D" synth -o "$WORK/seq" --frames 60 >/dev/null
"$S2D" densemap "$WORK/seq" -o "$WORK/binary" --backend delaunay --no-eval >/dev/null 2>&1
"$S2D" densemap "$WORK/seq" -o "$WORK/ascii" --backend delaunay --no-eval --ascii >/dev/null 2>&1

status=0
for kind in binary ascii; do
  ply="$WORK/$kind/map.ply"
  echo "== $kind: $ply ($(sed -n 2p "$ply"))"
  # CloudCompare command-line mode: load, export as ASCII x y z r g b.
  rm -f "$WORK/$kind/cc.asc"
  xvfb-run -a CloudCompare -SILENT -NO_TIMESTAMP -O "$ply" \
    -C_EXPORT_FMT ASC -PREC 6 -SEP SPACE -SAVE_CLOUDS FILE "$WORK/$kind/cc.asc" \
    >"$WORK/$kind/cc.log" 2>&1 || { echo "CloudCompare failed, see $WORK/$kind/cc.log"; status=1; }
  # MeshLab's batch tool: load, save as ASCII PLY with vertex colours.
  rm -f "$WORK/$kind/ml.ply"
  xvfb-run -a meshlabserver -i "$ply" -o "$WORK/$kind/ml.ply" -m vc sa \
    >"$WORK/$kind/ml.log" 2>&1 || { echo "meshlabserver failed, see $WORK/$kind/ml.log"; status=1; }
  /usr/bin/python3 - "$ply" "$WORK/$kind/cc.asc" "$WORK/$kind/ml.ply" <<'EOF' || status=1
import sys
import numpy as np

def read_ply(path):
    """x y z red green blue of a PLY vertex element (ascii or binary_little_endian)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().splitlines()
    fmt = header[1].split()[1]
    count, props, in_vertex = 0, [], False
    types = {"float": "<f4", "float32": "<f4", "double": "<f8", "uchar": "u1", "uint8": "u1",
             "int": "<i4", "uint": "<u4", "short": "<i2", "ushort": "<u2", "char": "i1"}
    for line in header:
        w = line.split()
        if w[0] == "element":
            in_vertex = w[1] == "vertex"
            if in_vertex:
                count = int(w[2])
        elif w[0] == "property" and in_vertex:
            props.append((w[-1], types[w[1]]))
    if fmt == "ascii":
        rows = data[end:].decode().split("\n")[:count]
        table = np.array([[float(v) for v in r.split()[:len(props)]] for r in rows])
        col = {name: table[:, i] for i, (name, _) in enumerate(props)}
    else:
        rec = np.frombuffer(data, dtype=np.dtype(props), count=count, offset=end)
        col = {name: rec[name].astype(np.float64) for name, _ in props}
    xyz = np.stack([col["x"], col["y"], col["z"]], 1)
    rgb = np.stack([col["red"], col["green"], col["blue"]], 1)
    return xyz, rgb

ours, cc_path, ml_path = sys.argv[1:4]
xyz, rgb = read_ply(ours)
cc = np.loadtxt(cc_path)
ml_xyz, ml_rgb = read_ply(ml_path)
ok = True
for name, other_xyz, other_rgb in (("CloudCompare", cc[:, :3], cc[:, 3:6]),
                                   ("MeshLab", ml_xyz, ml_rgb)):
    same_count = len(other_xyz) == len(xyz)
    if same_count:
        dxyz = np.abs(other_xyz - xyz).max()
        drgb = np.abs(other_rgb - rgb).max()
    else:
        dxyz = drgb = float("nan")
    good = same_count and dxyz < 1e-5 and drgb == 0
    ok &= good
    print(f"  {name:12s}: {len(other_xyz)} points (ours {len(xyz)}), max |dxyz| {dxyz:.2e} m, "
          f"max |drgb| {drgb:.0f}, first point {other_xyz[0].round(6).tolist()} "
          f"(ours {xyz[0].round(6).tolist()}) -> {'OK' if good else 'MISMATCH'}")
sys.exit(0 if ok else 1)
EOF
done
[ "$status" = 0 ] && echo "PLY viewers: OK" || echo "PLY viewers: FAILED"
exit "$status"
