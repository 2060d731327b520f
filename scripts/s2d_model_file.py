"""Reader/writer of s2d model files (*.s2dm); the format is documented in
densify/include/s2d/densify/model_file.h. Used by convert_authors_model.py and
the tests. Needs only numpy.

    python3 scripts/s2d_model_file.py upgrade IN OUT
rewrites a format-1 file as format 2 (adds the CRC-32 trailer; every other
byte unchanged, so the weights are bit for bit the same)."""
import os
import struct
import sys
import zlib

import numpy as np

MAGIC = b"S2DMODEL"
END = b"S2DEND\0\0"
FORMAT_VERSION = 2  # written; 1 (no checksum) is still read
DTYPE_F32, DTYPE_F16 = 1, 2

# ModelSpec fields in the order of ModelSpec::VisitFields, with the C++ defaults.
SPEC_DEFAULTS = [
    ("modality", "rgbd"),
    ("encoder_layers", 18),
    ("first_layer", "conv"),
    ("decoder", "upproj"),
    ("input_height", 228),
    ("input_width", 304),
    ("output_height", 228),
    ("output_width", 304),
    ("resize_height", 240),
    ("rgb_mean", [0.485, 0.456, 0.406]),
    ("rgb_std", [0.229, 0.224, 0.225]),
    ("depth_scale", 1.0),
]


def spec_to_text(spec):
    unknown = set(spec) - {k for k, _ in SPEC_DEFAULTS}
    if unknown:
        raise ValueError("unknown spec fields: %s" % sorted(unknown))
    lines = []
    for key, default in SPEC_DEFAULTS:
        v = spec.get(key, default)
        if isinstance(default, list):
            v = ", ".join(repr(float(x)) for x in v)
        elif isinstance(default, float):
            v = repr(float(v))
        lines.append("%s: %s" % (key, v))
    return "\n".join(lines) + "\n"


def write(path, spec, tensors, fp16=False, notes="", version=FORMAT_VERSION):
    """spec: a dict (spec_to_text) or the spec text itself; tensors: list of
    (name, array-like). Written atomically."""
    out = bytearray(MAGIC)
    out += struct.pack("<I", version)
    spec_text = spec if isinstance(spec, str) else spec_to_text(spec)
    for block in (spec_text.encode(), notes.encode()):
        out += struct.pack("<I", len(block)) + block
    out += struct.pack("<I", len(tensors))
    for name, value in tensors:
        a = np.ascontiguousarray(np.asarray(value, dtype=np.float32))
        raw = name.encode()
        out += struct.pack("<I", len(raw)) + raw
        out += struct.pack("<BB", DTYPE_F16 if fp16 else DTYPE_F32, a.ndim)
        out += struct.pack("<%dq" % a.ndim, *a.shape)
        out += a.astype("<f2" if fp16 else "<f4").tobytes()
    out += END
    if version >= 2:
        out += struct.pack("<I", zlib.crc32(bytes(out)))
    _write_atomic(path, bytes(out))


def _write_atomic(path, data):
    tmp = path + ".tmp%d" % os.getpid()
    try:
        with open(tmp, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def read(path):
    """Returns (version, spec_text, notes, [(name, float32 array)])."""
    data = open(path, "rb").read()
    pos = 0

    def take(n):
        nonlocal pos
        if pos + n > len(data):
            raise ValueError("%s: truncated" % path)
        pos += n
        return data[pos - n:pos]

    if take(8) != MAGIC:
        raise ValueError("%s: not an s2d model file" % path)
    version, = struct.unpack("<I", take(4))
    if version not in (1, 2):
        raise ValueError("%s: format version %d, this reader reads 1 and 2" % (path, version))
    if version >= 2:
        if len(data) < 16:
            raise ValueError("%s: truncated" % path)
        stored, = struct.unpack("<I", data[-4:])
        if stored != zlib.crc32(data[:-4]):
            raise ValueError("%s: corrupted: checksum mismatch" % path)
        data = data[:-4]
    spec_text = take(struct.unpack("<I", take(4))[0]).decode()
    notes = take(struct.unpack("<I", take(4))[0]).decode()
    tensors = []
    for _ in range(struct.unpack("<I", take(4))[0]):
        name = take(struct.unpack("<I", take(4))[0]).decode()
        dtype, ndim = struct.unpack("<BB", take(2))
        shape = struct.unpack("<%dq" % ndim, take(8 * ndim))
        n = int(np.prod(shape)) if ndim else 1
        fmt = "<f2" if dtype == DTYPE_F16 else "<f4"
        a = np.frombuffer(take(n * (2 if dtype == DTYPE_F16 else 4)), dtype=fmt)
        tensors.append((name, a.astype(np.float32).reshape(shape)))
    if take(8) != END or pos != len(data):
        raise ValueError("%s: no end marker" % path)
    return version, spec_text, notes, tensors


def upgrade(src, dst):
    """Format 1 -> 2: the same bytes with version 2 and the checksum appended."""
    version = read(src)[0]  # validates the structure
    data = open(src, "rb").read()
    if version != 1:
        raise ValueError("%s: already format %d" % (src, version))
    out = data[:8] + struct.pack("<I", 2) + data[12:]
    _write_atomic(dst, out + struct.pack("<I", zlib.crc32(out)))


if __name__ == "__main__":
    if len(sys.argv) != 4 or sys.argv[1] != "upgrade":
        sys.exit("usage: s2d_model_file.py upgrade IN OUT")
    upgrade(sys.argv[2], sys.argv[3])
