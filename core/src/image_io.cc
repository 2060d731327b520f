#include "s2d/core/image_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <vector>

#include "readers/readers.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/limits.h"

namespace s2d {
namespace {

uint32_t BigEndian(const unsigned char* p, int n) {
  uint32_t v = 0;
  for (int i = 0; i < n; ++i) v = (v << 8) | p[i];
  return v;
}

int32_t LittleEndian32(const unsigned char* p) {
  return int32_t(uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 |
                 uint32_t(p[3]) << 24);
}

void ParsePnm(std::ifstream& in, uint64_t file_size, const std::string& path, ImageHeader* h) {
  in.seekg(0);
  std::string magic, w, ht, maxval;
  readers::PnmHeaderToken(in, &magic);
  const char kind = magic.size() == 2 ? magic[1] : '?';
  if (!readers::PnmHeaderToken(in, &w) || !readers::PnmHeaderToken(in, &ht)) {
    ThrowFileError(path, "truncated PGM/PPM header");
  }
  h->width = readers::PnmNumber(w, path);
  h->height = readers::PnmNumber(ht, path);
  h->channels = (kind == '3' || kind == '6') ? 3 : 1;
  CheckFrameSize(h->width, h->height, path);
  if (kind == '1' || kind == '4') {
    h->bit_depth = 1;
  } else {
    if (!readers::PnmHeaderToken(in, &maxval)) ThrowFileError(path, "truncated PGM/PPM header");
    const int max_value = readers::PnmNumber(maxval, path);
    if (max_value < 1 || max_value > 65535) {
      ThrowFileError(path, "PGM/PPM maxval " + maxval + " is outside 1..65535");
    }
    h->bit_depth = max_value > 255 ? 16 : 8;
  }
  // Binary data must fit in the file; ASCII needs at least 2 bytes a sample.
  const uint64_t samples = uint64_t(h->width) * h->height * h->channels;
  const std::streamoff header = in.tellg();
  const uint64_t data = header < 0 ? 0 : file_size - uint64_t(header);
  uint64_t needed = 0;
  if (kind == '5' || kind == '6') needed = samples * (h->bit_depth / 8);
  if (kind == '4') needed = uint64_t((h->width + 7) / 8) * h->height;
  if (kind == '1' || kind == '2' || kind == '3') needed = samples;  // one char + separator, roughly
  if (needed > data) {
    ThrowFileError(path, "truncated: the PGM/PPM header claims " + std::to_string(h->width) +
                             "x" + std::to_string(h->height) + " (" + std::to_string(needed) +
                             " bytes of samples) but the file holds " + std::to_string(data));
  }
}

void ParseJpeg(std::ifstream& in, uint64_t file_size, const std::string& path, ImageHeader* h) {
  // Markers up to the first SOFn; each segment carries its length.
  uint64_t pos = 2;
  bool found = false;
  while (pos + 4 <= file_size) {
    unsigned char m[4];
    in.seekg(std::streamoff(pos));
    if (!in.read(reinterpret_cast<char*>(m), 4)) break;
    if (m[0] != 0xFF) ThrowFileError(path, "corrupt JPEG: no marker at byte " + std::to_string(pos));
    if (m[1] == 0xFF) {  // fill byte
      ++pos;
      continue;
    }
    const int marker = m[1];
    const uint32_t length = BigEndian(m + 2, 2);
    const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 &&
                     marker != 0xCC;
    if (sof) {
      unsigned char f[6];
      if (!in.read(reinterpret_cast<char*>(f), 6)) break;
      h->height = int(BigEndian(f + 1, 2));
      h->width = int(BigEndian(f + 3, 2));
      h->channels = f[5];
      h->bit_depth = f[0];
      found = true;
      break;
    }
    if (marker == 0xD9 || marker == 0xDA || length < 2) break;  // EOI / scan before any SOF
    pos += 2 + length;
  }
  if (!found) ThrowFileError(path, "corrupt JPEG: no frame header (SOF) before the image data");
  CheckFrameSize(h->width, h->height, path);
  // Entropy-coded data never holds FF D9 (an FF there is followed by 00 or a
  // restart marker), so a file cut short has no end-of-image marker in its tail;
  // some writers append bytes after it, hence a search over the tail.
  // From the frame header on only: an EXIF thumbnail before it has its own EOI.
  const uint64_t tail = std::min<uint64_t>(file_size - pos, 4096);
  std::vector<char> end(tail);
  in.clear();
  in.seekg(std::streamoff(file_size - tail));
  in.read(end.data(), std::streamsize(tail));
  bool has_eoi = false;
  for (size_t i = 0; i + 1 < end.size(); ++i) {
    if (uint8_t(end[i]) == 0xFF && uint8_t(end[i + 1]) == 0xD9) has_eoi = true;
  }
  if (!has_eoi) ThrowFileError(path, "truncated JPEG: no end-of-image marker");
}

// Classic TIFF ("II*\0" / "MM\0*") and BigTIFF ("II+\0" / "MM\0+"): the first
// IFD, which is the page cv::imread decodes. Uncompressed data must fit in the
// file; compressed data has no such bound, so only the frame limits apply.
void ParseTiff(std::ifstream& in, uint64_t file_size, const std::string& path, ImageHeader* h) {
  unsigned char head[16] = {};
  in.seekg(0);
  in.read(reinterpret_cast<char*>(head), sizeof(head));
  const bool little = head[0] == 'I';
  auto read_uint = [&](const unsigned char* p, int n) {
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v = v << 8 | p[little ? n - 1 - i : i];
    return v;
  };
  const bool big = read_uint(head + 2, 2) == 43;
  const int offset_bytes = big ? 8 : 4, count_bytes = big ? 8 : 2, entry_bytes = big ? 20 : 12;
  const uint64_t ifd = big ? read_uint(head + 8, 8) : read_uint(head + 4, 4);
  unsigned char count_raw[8] = {};
  in.clear();
  in.seekg(std::streamoff(std::min<uint64_t>(ifd, file_size)));
  if (ifd > file_size - count_bytes || !in.read(reinterpret_cast<char*>(count_raw), count_bytes)) {
    ThrowFileError(path, "corrupt TIFF: the first IFD offset " + std::to_string(ifd) +
                             " lies outside the " + std::to_string(file_size) + "-byte file");
  }
  const uint64_t entries = read_uint(count_raw, count_bytes);
  if (entries > (file_size - ifd - count_bytes) / entry_bytes) {
    ThrowFileError(path, "corrupt TIFF: the first IFD claims " + std::to_string(entries) +
                             " entries, more than the file holds");
  }
  uint64_t width = 0, height = 0, bits = 1, samples = 1, compression = 1;
  std::vector<unsigned char> table(size_t(entries * entry_bytes));
  in.seekg(std::streamoff(ifd + count_bytes));
  in.read(reinterpret_cast<char*>(table.data()), std::streamsize(table.size()));
  for (uint64_t i = 0; i < entries; ++i) {
    const unsigned char* e = table.data() + i * entry_bytes;
    const uint64_t tag = read_uint(e, 2), type = read_uint(e + 2, 2);
    const unsigned char* value = e + 4 + offset_bytes;  // first value, when it is stored inline
    // SHORT or LONG (LONG8 in BigTIFF); a BitsPerSample list stored elsewhere
    // lists equal values in practice, so 8 stands in for it (the common case).
    const int size = type == 3 ? 2 : type == 4 ? 4 : type == 16 ? 8 : 0;
    // An 8-byte value does not fit a classic TIFF's 4-byte value field (LONG8
    // is BigTIFF's): reading it inline would run past the entry.
    if (size == 0 || size > offset_bytes) continue;
    const uint64_t v = read_uint(value, size);
    const bool inline_value = read_uint(e + 4, offset_bytes) * size <= uint64_t(offset_bytes);
    if (tag == 256) width = v;
    if (tag == 257) height = v;
    if (tag == 258) bits = inline_value ? v : 8;
    if (tag == 259) compression = v;
    if (tag == 277) samples = v;
  }
  if (width == 0 || height == 0) ThrowFileError(path, "corrupt TIFF: no image width or length");
  h->width = int(std::min<uint64_t>(width, 1u << 30));
  h->height = int(std::min<uint64_t>(height, 1u << 30));
  h->channels = int(std::min<uint64_t>(samples, 1u << 16));
  h->bit_depth = int(std::min<uint64_t>(bits, 1u << 16));
  CheckFrameSize(h->width, h->height, path);
  const uint64_t needed = (uint64_t(h->width) * h->channels * h->bit_depth + 7) / 8 * h->height;
  if (compression == 1 && needed > file_size) {
    ThrowFileError(path, "truncated: the TIFF header claims " + std::to_string(h->width) + "x" +
                             std::to_string(h->height) + " uncompressed (" +
                             std::to_string(needed) + " bytes of samples) but the file holds " +
                             std::to_string(file_size));
  }
}

}  // namespace

namespace readers {

int PnmNumber(const std::string& token, const std::string& path) {
  if (token.empty() || token.size() > 9 ||
      !std::all_of(token.begin(), token.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    ThrowFileError(path, "bad PGM/PPM header field '" + token + "'");
  }
  return std::stoi(token);
}

bool PnmHeaderToken(std::istream& in, std::string* token) {
  token->clear();
  int c;
  while ((c = in.get()) != EOF) {
    if (c == '#') {
      while ((c = in.get()) != EOF && c != '\n') {
      }
      continue;
    }
    if (std::isspace(c)) {
      if (!token->empty()) return true;
      continue;
    }
    token->push_back(char(c));
    if (token->size() > 20) return true;  // no header field is this long
  }
  return !token->empty();
}

}  // namespace readers

std::optional<ImageHeader> CheckImageFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowFileError(path, FileExists(path) ? "cannot open image" : "image does not exist");
  in.seekg(0, std::ios::end);
  const uint64_t file_size = uint64_t(std::max<std::streamoff>(0, in.tellg()));
  in.seekg(0);
  unsigned char b[32] = {};
  in.read(reinterpret_cast<char*>(b), sizeof(b));
  const size_t got = size_t(in.gcount());
  in.clear();
  ImageHeader h;
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (got >= 8 && std::memcmp(b, kPng, 8) == 0) {
    if (got < 26 || std::memcmp(b + 12, "IHDR", 4) != 0) {
      ThrowFileError(path, "corrupt PNG: no IHDR header");
    }
    const uint32_t w = BigEndian(b + 16, 4), ht = BigEndian(b + 20, 4);
    // Clamped so that a 2^31-or-more side reaches the check as too large, not negative.
    h.width = int(std::min<uint32_t>(w, 1u << 30));
    h.height = int(std::min<uint32_t>(ht, 1u << 30));
    h.bit_depth = b[24];
    const int color_type = b[25];
    h.channels = color_type == 0 || color_type == 3 ? 1 : color_type == 2 ? 3 : color_type == 4 ? 2 : 4;
    CheckFrameSize(h.width, h.height, path);
    return h;
  }
  if (got >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) {
    ParseJpeg(in, file_size, path, &h);
    return h;
  }
  if (got >= 2 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6') {
    ParsePnm(in, file_size, path, &h);
    return h;
  }
  if (got >= 8 && ((b[0] == 'I' && b[1] == 'I' && (b[2] == 42 || b[2] == 43) && b[3] == 0) ||
                   (b[0] == 'M' && b[1] == 'M' && b[2] == 0 && (b[3] == 42 || b[3] == 43)))) {
    ParseTiff(in, file_size, path, &h);
    return h;
  }
  if (got >= 30 && b[0] == 'B' && b[1] == 'M') {
    const int32_t w = LittleEndian32(b + 18), ht = LittleEndian32(b + 22);
    const int bits = b[28] | b[29] << 8;
    // INT32_MIN has no absolute value: keep it out of range instead.
    const int64_t aw = std::abs(int64_t(w)), ah = std::abs(int64_t(ht));
    CheckFrameSize(int(std::min<int64_t>(aw, 1 << 30)), int(std::min<int64_t>(ah, 1 << 30)), path);
    h.width = int(aw);
    h.height = int(ah);
    h.channels = bits == 32 ? 4 : bits == 24 ? 3 : 1;
    // Rows are padded to 4 bytes. RLE can make 4/8-bit files smaller than
    // their size, so only the 24/32-bit formats (never RLE) are bounded.
    if (bits == 24 || bits == 32) {
      const uint64_t row = (uint64_t(h.width) * bits / 8 + 3) / 4 * 4;
      if (row * h.height > file_size) {
        ThrowFileError(path, "truncated: the BMP header claims " + std::to_string(h.width) + "x" +
                                 std::to_string(h.height) + " but the file holds only " +
                                 std::to_string(file_size) + " bytes");
      }
    }
    return h;
  }
  return std::nullopt;  // a format OpenCV may still decode
}

cv::Mat ReadImageFile(const std::string& path, int imread_flags, const std::string& what) {
  if (!FileExists(path)) ThrowFileError(path, what + " does not exist");
  CheckImageFile(path);
  cv::Mat image;
  try {
    image = cv::imread(path, imread_flags);
  } catch (const cv::Exception& e) {
    ThrowFileError(path, "cannot decode " + what + ": " + e.err);
  }
  if (image.empty()) ThrowFileError(path, "cannot decode " + what + " (truncated or not an image)");
  CheckFrameSize(image.cols, image.rows, path);
  return image;
}

cv::Mat ReadRgb(const std::string& path) {
  cv::Mat bgr = ReadImageFile(path, cv::IMREAD_COLOR, "colour image");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

void WriteImage(const std::string& path, const cv::Mat& image, bool rgb_order) {
  cv::Mat out = image;
  if (rgb_order && image.channels() == 3) cv::cvtColor(image, out, cv::COLOR_RGB2BGR);
  AtomicWrite(path, [&](const std::string& tmp) {
    if (!cv::imwrite(tmp, out)) ThrowFileError(tmp, "cannot write image");
  });
}

void WriteRgb(const std::string& path, const cv::Mat& rgb) { WriteImage(path, rgb, true); }

cv::Mat ReadDepth16(const std::string& path, double units_per_metre, int invalid_value,
                    cv::Size expected_size) {
  CheckPositiveFinite(units_per_metre, path, "depth units per metre");
  // Unchanged, not grey: a colour file converted to grey would pass as depth.
  cv::Mat raw = ReadImageFile(path, cv::IMREAD_UNCHANGED, "depth image");
  if (raw.type() != CV_16UC1) {
    ThrowFileError(path, "depth image is not 16-bit single channel (it has " +
                             std::to_string(raw.channels()) + " channel(s) of " +
                             (raw.depth() == CV_16U ? "16" : raw.depth() == CV_8U ? "8" : "other") +
                             "-bit samples)");
  }
  if (expected_size.area() > 0 && raw.size() != expected_size) {
    ThrowFileError(path, "depth image is " + std::to_string(raw.cols) + "x" +
                             std::to_string(raw.rows) + ", expected " +
                             std::to_string(expected_size.width) + "x" +
                             std::to_string(expected_size.height));
  }
  cv::Mat depth(raw.size(), CV_32F);
  for (int r = 0; r < raw.rows; ++r) {
    const uint16_t* in = raw.ptr<uint16_t>(r);
    float* out = depth.ptr<float>(r);
    for (int c = 0; c < raw.cols; ++c) {
      out[c] = (in[c] == 0 || in[c] == invalid_value)
                   ? 0.f
                   : static_cast<float>(in[c] / units_per_metre);
    }
  }
  return depth;
}

void WriteDepth16(const std::string& path, const cv::Mat& depth_m, double units_per_metre) {
  Require(depth_m.type() == CV_32F, "WriteDepth16: depth must be CV_32F (" + path + ")");
  cv::Mat raw(depth_m.size(), CV_16U);
  for (int r = 0; r < depth_m.rows; ++r) {
    const float* in = depth_m.ptr<float>(r);
    uint16_t* out = raw.ptr<uint16_t>(r);
    for (int c = 0; c < depth_m.cols; ++c) {
      const double v = std::round(in[c] * units_per_metre);
      out[c] = (std::isfinite(v) && v > 0 && v < 65535) ? static_cast<uint16_t>(v) : 0;
    }
  }
  AtomicWrite(path, [&](const std::string& tmp) {
    if (!cv::imwrite(tmp, raw)) ThrowFileError(tmp, "cannot write depth image");
  });
}

cv::Mat ColorizeDepth(const cv::Mat& depth_m, double min_m, double max_m) {
  CV_Assert(depth_m.type() == CV_32F);
  if (max_m <= 0) {
    std::vector<float> valid;
    for (int r = 0; r < depth_m.rows; ++r) {
      const float* p = depth_m.ptr<float>(r);
      for (int c = 0; c < depth_m.cols; ++c)
        if (p[c] > 0 && std::isfinite(p[c])) valid.push_back(p[c]);
    }
    if (valid.empty()) {
      max_m = 1;
    } else {
      const size_t k = std::min(valid.size() - 1, static_cast<size_t>(0.99 * valid.size()));
      std::nth_element(valid.begin(), valid.begin() + k, valid.end());
      max_m = std::max<double>(valid[k], min_m + 1e-3);
    }
  }
  cv::Mat scaled(depth_m.size(), CV_8U);
  cv::Mat invalid(depth_m.size(), CV_8U);
  for (int r = 0; r < depth_m.rows; ++r) {
    const float* p = depth_m.ptr<float>(r);
    for (int c = 0; c < depth_m.cols; ++c) {
      const bool ok = p[c] > 0 && std::isfinite(p[c]);
      invalid.at<uint8_t>(r, c) = ok ? 0 : 255;
      // Near = warm (red), far = cold (blue), as the paper's figures.
      const double t = ok ? (p[c] - min_m) / (max_m - min_m) : 0;
      scaled.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(255 * (1 - std::clamp(t, 0.0, 1.0)));
    }
  }
  cv::Mat bgr, rgb;
  cv::applyColorMap(scaled, bgr, cv::COLORMAP_TURBO);
  bgr.setTo(cv::Scalar::all(0), invalid);
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

}  // namespace s2d
