"""Reader/writer of s2d model files (*.s2d); the format is documented in
densify/include/s2d/densify/model_file.h. Used by convert_authors_model.py and
the tests. Needs only numpy."""
import os
import struct

import numpy as np

MAGIC = b"S2DMODEL"
END = b"S2DEND\0\0"
FORMAT_VERSION = 1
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
    """tensors: list of (name, array-like). Written atomically."""
    out = bytearray(MAGIC)
    out += struct.pack("<I", version)
    for block in (spec_to_text(spec).encode(), notes.encode()):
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
    tmp = path + ".tmp%d" % os.getpid()
    with open(tmp, "wb") as f:
        f.write(out)
    os.replace(tmp, path)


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
    if take(8) != END:
        raise ValueError("%s: no end marker" % path)
    return version, spec_text, notes, tensors
