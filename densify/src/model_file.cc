// Model file reader/writer (format in model_file.h) and ModelSpec::Check.
#include "s2d/densify/model_file.h"

#include <opencv2/core.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/limits.h"
#include "s2d/core/text.h"

namespace s2d {

namespace {

constexpr char kMagic[8] = {'S', '2', 'D', 'M', 'O', 'D', 'E', 'L'};
constexpr char kEndMarker[8] = {'S', '2', 'D', 'E', 'N', 'D', '\0', '\0'};
constexpr uint8_t kDtypeF32 = 1;
constexpr uint8_t kDtypeF16 = 2;

bool OneOf(const std::string& v, std::initializer_list<const char*> options) {
  for (const char* o : options) {
    if (v == o) return true;
  }
  return false;
}

// Writes each ModelSpec field as "key: value".
struct SpecWriter {
  std::ostringstream out;
  void operator()(const char* key, const std::string& v) { out << key << ": " << v << "\n"; }
  void operator()(const char* key, int v) { out << key << ": " << v << "\n"; }
  void operator()(const char* key, bool v) { out << key << ": " << (v ? "true" : "false") << "\n"; }
  void operator()(const char* key, double v) {
    out << key << ": " << std::setprecision(17) << v << "\n";
  }
  void operator()(const char* key, const std::vector<double>& v) {
    out << key << ": ";
    for (size_t i = 0; i < v.size(); ++i) out << (i ? ", " : "") << std::setprecision(17) << v[i];
    out << "\n";
  }
};

// Parses the values collected from the text into the ModelSpec fields.
struct SpecReader {
  std::map<std::string, std::string> values;
  std::string origin;
  std::vector<std::string> missing;

  std::optional<std::string> Take(const char* key) {
    auto it = values.find(key);
    if (it == values.end()) {
      missing.push_back(key);
      return std::nullopt;
    }
    std::string value = it->second;
    values.erase(it);
    return value;
  }
  double ParseDouble(const char* key, const std::string& text) {
    std::istringstream in(text);
    double v;
    in >> v;
    if (in.fail() || !(in >> std::ws).eof()) {
      throw Error(origin + ": spec field " + key + " = '" + text + "' is not a number");
    }
    return v;
  }
  void operator()(const char* key, std::string& v) {
    if (auto t = Take(key)) v = *t;
  }
  void operator()(const char* key, int& v) {
    if (auto t = Take(key)) {
      const double d = ParseDouble(key, *t);
      // Range first: converting a double beyond int to int is undefined.
      if (!(d >= std::numeric_limits<int>::min() && d <= std::numeric_limits<int>::max()) ||
          d != std::floor(d)) {
        throw Error(origin + ": spec field " + key + " = '" + *t + "' is not an integer in int's range");
      }
      v = int(d);
    }
  }
  void operator()(const char* key, double& v) {
    if (auto t = Take(key)) v = ParseDouble(key, *t);
  }
  void operator()(const char* key, bool& v) {
    if (auto t = Take(key)) {
      if (*t != "true" && *t != "false") {
        throw Error(origin + ": spec field " + key + " = '" + *t + "' is not true or false");
      }
      v = *t == "true";
    }
  }
  void operator()(const char* key, std::vector<double>& v) {
    if (auto t = Take(key)) {
      v.clear();
      for (const std::string& item : Split(*t, ',')) v.push_back(ParseDouble(key, Trim(item)));
    }
  }
};

// Bounds-checked reader of the file's bytes.
class ByteReader {
 public:
  ByteReader(const std::string& path, const std::string& bytes) : path_(path), bytes_(bytes) {}

  void Read(void* dst, size_t n, const char* what) {
    if (n > end_ - pos_) {
      ThrowFileError(path_, std::string("truncated: file ends inside ") + what + " (byte " +
                                std::to_string(pos_) + " of " + std::to_string(bytes_.size()) +
                                ")");
    }
    if (n == 0) return;  // dst may be null (an empty tensor)
    std::memcpy(dst, bytes_.data() + pos_, n);
    pos_ += n;
  }
  template <class T>
  T Get(const char* what) {
    T v;
    Read(&v, sizeof(T), what);
    return v;
  }
  std::string String(const char* what) {
    const uint32_t n = Get<uint32_t>(what);
    if (n > end_ - pos_) {
      ThrowFileError(path_, std::string("truncated or corrupt: ") + what + " claims " +
                                std::to_string(n) + " bytes but only " +
                                std::to_string(end_ - pos_) + " remain");
    }
    std::string s(bytes_.data() + pos_, n);
    pos_ += n;
    return s;
  }
  size_t Remaining() const { return end_ - pos_; }
  // Stops reading `n` bytes before the end (a trailer such as the checksum).
  void Truncate(size_t n) { end_ = bytes_.size() - n; }

 private:
  const std::string& path_;
  const std::string& bytes_;
  size_t pos_ = 0;
  size_t end_ = bytes_.size();
};

template <class T>
void Put(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}
void PutString(std::string& out, const std::string& s) {
  Put<uint32_t>(out, uint32_t(s.size()));
  out += s;
}

// CRC-32 (IEEE 802.3, reflected, as zlib's crc32 and Python's zlib.crc32).
uint32_t Crc32(const char* data, size_t n) {
  static const auto table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t crc = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) crc = table[(crc ^ uint8_t(data[i])) & 0xFF] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

int64_t Product(const std::vector<int64_t>& shape) {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

}  // namespace

void ModelSpec::Check() const {
  auto bad = [](const std::string& field, const std::string& value, const std::string& why) {
    throw Error("model spec: " + field + " = " + value + ": " + why);
  };
  if (!OneOf(modality, {"rgb", "rgbd", "d"})) bad("modality", modality, "must be rgb, rgbd or d");
  if (encoder_layers != 18 && encoder_layers != 34 && encoder_layers != 50) {
    bad("encoder_layers", std::to_string(encoder_layers), "must be 18, 34 or 50");
  }
  if (!OneOf(first_layer, {"conv", "depthwise", "chandrop"})) {
    bad("first_layer", first_layer, "must be conv, depthwise or chandrop");
  }
  if (!OneOf(decoder, {"deconv2", "deconv3", "upconv", "upproj"})) {
    bad("decoder", decoder, "must be deconv2, deconv3, upconv or upproj");
  }
  const std::pair<const char*, int> sizes[] = {{"input_height", input_height},
                                               {"input_width", input_width},
                                               {"output_height", output_height},
                                               {"output_width", output_width},
                                               {"resize_height", resize_height}};
  for (const auto& [name, v] : sizes) {
    if (v < 1 || v > 16384) bad(name, std::to_string(v), "must be in 1..16384 px");
  }
  if (rgb_mean.size() != 3) bad("rgb_mean", std::to_string(rgb_mean.size()) + " values", "needs 3");
  if (rgb_std.size() != 3) bad("rgb_std", std::to_string(rgb_std.size()) + " values", "needs 3");
  for (double s : rgb_std) {
    if (!(s > 0)) bad("rgb_std", std::to_string(s), "must be > 0");
  }
  if (!(depth_scale > 0) || !std::isfinite(depth_scale)) {
    bad("depth_scale", std::to_string(depth_scale), "must be > 0");
  }
  if (!OneOf(depth_prefill, {"none", "nearest", "delaunay", "bilateral", "bilateral+delaunay",
                             "bilateral+delaunay+minmax"})) {
    bad("depth_prefill", depth_prefill,
        "must be none, nearest, delaunay, bilateral, bilateral+delaunay or "
        "bilateral+delaunay+minmax");
  }
  if (depth_prefill != "none" && !UsesDepth()) {
    bad("depth_prefill", depth_prefill, "needs a modality with depth (rgbd or d), not " + modality);
  }
  if (depth_prefill.rfind("bilateral", 0) == 0 && modality != "rgbd") {
    bad("depth_prefill", depth_prefill, "is guided by the image: needs modality rgbd, not " + modality);
  }
  if (predict_residual && depth_prefill == "none") {
    bad("predict_residual", "true", "needs a depth_prefill other than none");
  }
  if (!(normalise_depth_to >= 0) || !std::isfinite(normalise_depth_to)) {
    bad("normalise_depth_to", std::to_string(normalise_depth_to), "must be >= 0 m (0 = off)");
  }
  if (normalise_depth_to > 0 && !UsesDepth()) {
    bad("normalise_depth_to", std::to_string(normalise_depth_to),
        "needs a modality with depth (rgbd or d), not " + modality);
  }
  if (sample_distance && !UsesDepth()) {
    bad("sample_distance", "true", "needs a modality with depth (rgbd or d), not " + modality);
  }
}

std::string ModelSpecToText(const ModelSpec& spec) {
  SpecWriter w;
  const_cast<ModelSpec&>(spec).VisitFields(w);
  return w.out.str();
}

ModelSpec ModelSpecFromText(const std::string& text, const std::string& origin) {
  SpecReader r;
  r.origin = origin;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (Trim(line).empty()) continue;
    const size_t colon = line.find(':');
    if (colon == std::string::npos) {
      throw Error(origin + ": spec line " + std::to_string(line_no) + " '" + line +
                  "' is not 'key: value'");
    }
    r.values[Trim(line.substr(0, colon))] = Trim(line.substr(colon + 1));
  }
  ModelSpec spec;
  spec.VisitFields(r);
  if (!r.values.empty()) {
    throw Error(origin + ": unknown spec field '" + r.values.begin()->first +
                "' (written by a newer s2d?)");
  }
  // Fields added after the first model files: older files keep the defaults,
  // which is what those files were trained with.
  for (const char* added : {"depth_prefill", "predict_residual", "decoder_skips", "sample_distance",
                            "normalise_depth_to"}) {
    r.missing.erase(std::remove(r.missing.begin(), r.missing.end(), added), r.missing.end());
  }
  if (!r.missing.empty()) throw Error(origin + ": spec lacks field '" + r.missing.front() + "'");
  try {
    spec.Check();
  } catch (const Error& e) {
    throw Error(origin + ": " + e.what());
  }
  return spec;
}

std::string ArchitectureSummary(const ModelSpec& spec) {
  return "encoder_layers=" + std::to_string(spec.encoder_layers) +
         ", first_layer=" + spec.first_layer + ", decoder=" + spec.decoder +
         ", modality=" + spec.modality +
         (spec.depth_prefill != "none" ? ", depth_prefill=" + spec.depth_prefill : "") +
         (spec.predict_residual ? ", residual" : "") + (spec.decoder_skips ? ", skips" : "") +
         (spec.sample_distance ? ", sample_distance" : "");
}

void WriteModelFile(const std::string& path, const ModelFile& file, bool fp16_storage) {
  std::string out;
  out.append(kMagic, 8);
  Put<uint32_t>(out, kModelFileVersion);
  PutString(out, ModelSpecToText(file.spec));
  PutString(out, file.notes);
  Put<uint32_t>(out, uint32_t(file.tensors.size()));
  for (const ModelTensor& t : file.tensors) {
    Require(int64_t(t.values.size()) == Product(t.shape),
            path + ": tensor " + t.name + " has " + std::to_string(t.values.size()) +
                " values for its shape");
    PutString(out, t.name);
    Put<uint8_t>(out, fp16_storage ? kDtypeF16 : kDtypeF32);
    Put<uint8_t>(out, uint8_t(t.shape.size()));
    for (int64_t d : t.shape) Put<int64_t>(out, d);
    if (fp16_storage) {
      cv::Mat f32(1, int(t.values.size()), CV_32F, const_cast<float*>(t.values.data())), f16;
      f32.convertTo(f16, CV_16F);
      out.append(reinterpret_cast<const char*>(f16.data), t.values.size() * 2);
    } else {
      out.append(reinterpret_cast<const char*>(t.values.data()), t.values.size() * 4);
    }
  }
  out.append(kEndMarker, 8);
  Put<uint32_t>(out, Crc32(out.data(), out.size()));
  AtomicWrite(path, [&](const std::string& tmp) {
    std::ofstream f(tmp, std::ios::binary);
    f.write(out.data(), std::streamsize(out.size()));
    f.close();
    if (!f) ThrowFileError(path, "cannot write the model file");
  });
}

bool IsModelFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char magic[8] = {};
  return f.read(magic, 8) && std::memcmp(magic, kMagic, 8) == 0;
}

ModelFile ReadModelFile(const std::string& path) {
  static_assert(sizeof(float) == 4, "IEEE float expected");
  std::ifstream f(path, std::ios::binary);
  if (!f) ThrowFileError(path, "cannot open the model file");
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  ByteReader in(path, bytes);
  char magic[8];
  in.Read(magic, 8, "the magic number");
  if (std::memcmp(magic, kMagic, 8) != 0) {
    ThrowFileError(path, "not an s2d model file (no S2DMODEL magic; a TorchScript or PyTorch "
                         "file? convert it with scripts/convert_authors_model.py or use "
                         "--backend torchscript)");
  }
  ModelFile file;
  file.format_version = in.Get<uint32_t>("the format version");
  if (file.format_version != kModelFileVersion && file.format_version != 1) {
    ThrowFileError(path, "format version " + std::to_string(file.format_version) +
                             ", this build reads 1 and " + std::to_string(kModelFileVersion));
  }
  // Checked before anything is parsed: a flipped bit anywhere (header, spec,
  // shapes, weights) must not run as a plausible model.
  if (file.format_version >= 2) {
    if (bytes.size() < 8 + 4 + 4) ThrowFileError(path, "truncated: no checksum");
    uint32_t stored;
    std::memcpy(&stored, bytes.data() + bytes.size() - 4, 4);
    const uint32_t actual = Crc32(bytes.data(), bytes.size() - 4);
    if (stored != actual) {
      char text[96];
      std::snprintf(text, sizeof(text), "stored CRC-32 %08x, computed %08x", stored, actual);
      ThrowFileError(path, std::string("corrupted: checksum mismatch (") + text +
                               "); the file was damaged after it was written, get a fresh copy");
    }
    in.Truncate(4);
  } else {
    Warn(path + ": model file format 1 has no checksum, so corruption cannot be detected; "
                "rewrite it as format " + std::to_string(kModelFileVersion) +
         " with scripts/s2d_model_file.py upgrade");
  }
  file.spec = ModelSpecFromText(in.String("the spec"), path);
  file.notes = in.String("the notes");
  const uint32_t count = in.Get<uint32_t>("the tensor count");
  for (uint32_t i = 0; i < count; ++i) {
    ModelTensor t;
    t.name = in.String("a tensor name");
    const std::string what = "tensor " + t.name;
    const uint8_t dtype = in.Get<uint8_t>(what.c_str());
    const uint8_t ndim = in.Get<uint8_t>(what.c_str());
    if (dtype != kDtypeF32 && dtype != kDtypeF16) {
      ThrowFileError(path, what + " has unknown dtype code " + std::to_string(dtype));
    }
    int64_t n = 1;
    for (int d = 0; d < ndim; ++d) {
      const int64_t size = in.Get<int64_t>(what.c_str());
      if (size < 0 || size > (int64_t(1) << 32)) {
        ThrowFileError(path, what + " has a corrupt shape");
      }
      t.shape.push_back(size);
      // No product of sizes may overflow (the file's bytes bound it below anyway).
      if (size > 0 && n > (int64_t(1) << 40) / size) {
        ThrowFileError(path, what + " has a corrupt shape (more than 2^40 values)");
      }
      n *= size;
    }
    const size_t element = dtype == kDtypeF16 ? 2 : 4;
    if (n > int64_t(in.Remaining() / element)) {
      ThrowFileError(path, "truncated: " + what + " needs " + std::to_string(n * element) +
                               " bytes but only " + std::to_string(in.Remaining()) + " remain");
    }
    t.values.resize(size_t(n));
    if (dtype == kDtypeF32) {
      in.Read(t.values.data(), size_t(n) * 4, what.c_str());
    } else {
      cv::Mat f16(1, int(n), CV_16F), f32;
      in.Read(f16.data, size_t(n) * 2, what.c_str());
      f16.convertTo(f32, CV_32F);
      std::memcpy(t.values.data(), f32.data, size_t(n) * 4);
    }
    file.tensors.push_back(std::move(t));
  }
  char end[8];
  in.Read(end, 8, "the end marker");
  if (std::memcmp(end, kEndMarker, 8) != 0 || in.Remaining() != 0) {
    ThrowFileError(path, "corrupt: no end marker after " + std::to_string(count) + " tensors");
  }
  return file;
}

}  // namespace s2d
