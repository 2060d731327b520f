// NYU Depth v2 in the HDF5 layout of the authors' preprocessing: a folder of
// <nnnnn>.h5, each with `rgb` uint8 (3, H, W) channel-first and `depth`
// float32 (H, W) metres. HDF5 stays inside this file (PRIVATE dependency).
#include <H5Cpp.h>

#include <algorithm>
#include <cmath>
#include <mutex>

#include "readers/readers.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/limits.h"

namespace s2d::readers {
namespace {

constexpr double kNominalRateHz = 30;  // the files store no time stamps
constexpr float kMaxNyuDepthM = 100;    // Kinect v1 indoors: 10 m at most

// Debian's HDF5 is built without thread safety: serialise every call.
std::mutex& Hdf5Mutex() {
  static std::mutex m;
  return m;
}

std::vector<hsize_t> Dims(const H5::DataSet& ds) {
  const H5::DataSpace space = ds.getSpace();
  std::vector<hsize_t> dims(static_cast<size_t>(space.getSimpleExtentNdims()));
  space.getSimpleExtentDims(dims.data());
  return dims;
}

std::string DimsString(const std::vector<hsize_t>& dims) {
  std::string s = "(";
  for (size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
  return s + ")";
}

H5::DataSet OpenDataset(const H5::H5File& file, const std::string& path, const char* name) {
  if (H5Lexists(file.getId(), name, H5P_DEFAULT) <= 0) {
    ThrowFileError(path, std::string("has no dataset '") + name +
                             "' (expected 'rgb' uint8 (3,H,W) and 'depth' float32 (H,W))");
  }
  return file.openDataSet(name);
}

void ReadH5Frame(const std::string& path, RgbdFrame* frame) {
  if (!FileExists(path)) ThrowFileError(path, "HDF5 file does not exist");
  std::lock_guard<std::mutex> lock(Hdf5Mutex());
  try {
    H5::Exception::dontPrint();
    const H5::H5File file(path, H5F_ACC_RDONLY);
    const H5::DataSet rgb = OpenDataset(file, path, "rgb");
    const H5::DataSet depth = OpenDataset(file, path, "depth");
    const std::vector<hsize_t> rd = Dims(rgb), dd = Dims(depth);
    if (rd.size() != 3 || rd[0] != 3) {
      ThrowFileError(path, "dataset 'rgb' has shape " + DimsString(rd) + ", expected (3, H, W)");
    }
    if (dd.size() != 2 || dd[0] != rd[1] || dd[1] != rd[2]) {
      ThrowFileError(path, "dataset 'depth' has shape " + DimsString(dd) + ", expected (" +
                               std::to_string(rd[1]) + ", " + std::to_string(rd[2]) +
                               ") to match 'rgb'");
    }
    if (rgb.getTypeClass() != H5T_INTEGER || rgb.getIntType().getSize() != 1) {
      ThrowFileError(path, "dataset 'rgb' is not uint8");
    }
    if (depth.getTypeClass() != H5T_FLOAT || depth.getFloatType().getSize() != 4) {
      ThrowFileError(path, "dataset 'depth' is not float32 (metres)");
    }
    // Before any allocation: the shape comes from the file.
    if (rd[1] > hsize_t(kMaxFrameSide) || rd[2] > hsize_t(kMaxFrameSide)) {
      ThrowFileError(path, "dataset 'rgb' has shape " + DimsString(rd) + ": larger than " +
                               std::to_string(kMaxFrameSide) + " px a side");
    }
    CheckFrameSize(static_cast<int>(rd[2]), static_cast<int>(rd[1]), path + ": dataset 'rgb'");
    const int h = static_cast<int>(rd[1]), w = static_cast<int>(rd[2]);
    std::vector<uint8_t> planes(static_cast<size_t>(3) * h * w);
    rgb.read(planes.data(), H5::PredType::NATIVE_UINT8);
    frame->rgb.create(h, w, CV_8UC3);
    const size_t plane = static_cast<size_t>(h) * w;
    for (int r = 0; r < h; ++r) {
      cv::Vec3b* out = frame->rgb.ptr<cv::Vec3b>(r);
      for (int c = 0; c < w; ++c) {
        const size_t i = static_cast<size_t>(r) * w + c;
        out[c] = cv::Vec3b(planes[i], planes[plane + i], planes[2 * plane + i]);
      }
    }
    frame->depth.create(h, w, CV_32F);
    depth.read(frame->depth.data, H5::PredType::NATIVE_FLOAT);
    // NaN / negative values would poison every metric downstream: treat as
    // "none". Depth beyond kMaxNyuDepthM is no Kinect measurement but a
    // corrupt or mis-scaled file (millimetres?): an error, not a quiet answer.
    int too_far = 0;
    float farthest = 0;
    for (int r = 0; r < h; ++r) {
      float* p = frame->depth.ptr<float>(r);
      for (int c = 0; c < w; ++c) {
        if (!(p[c] > 0) || !std::isfinite(p[c])) p[c] = 0;
        if (p[c] > kMaxNyuDepthM) {
          ++too_far;
          farthest = std::max(farthest, p[c]);
        }
      }
    }
    if (too_far > 0) {
      ThrowFileError(path, "dataset 'depth' has " + std::to_string(too_far) +
                               " pixels beyond " + std::to_string(int(kMaxNyuDepthM)) +
                               " m (up to " + std::to_string(farthest) +
                               "): not metres, or corrupt");
    }
  } catch (const H5::Exception& e) {
    ThrowFileError(path, "cannot read HDF5 file: " + e.getDetailMsg());
  }
}

std::vector<std::string> H5Files(const std::string& dir) {
  std::vector<std::string> files;
  for (const std::string& n : ListDirectory(dir)) {
    if (Extension(n) == ".h5" && FileExists(JoinPath(dir, n))) files.push_back(n);
  }
  return files;
}

}  // namespace

bool LooksLikeNyuH5(const std::string& dir) { return !H5Files(dir).empty(); }

std::unique_ptr<RgbdSequence> OpenNyuH5(const std::string& dir, const SequenceOptions& o) {
  const std::vector<std::string> files = H5Files(dir);
  if (files.empty()) ThrowFileError(dir, "no <nnnnn>.h5 files");
  std::vector<FrameEntry> entries;
  for (size_t i = 0; i < files.size(); ++i) {
    FrameEntry e;
    e.timestamp = i / kNominalRateHz;
    e.name = Stem(files[i]);
    e.rgb_path = JoinPath(dir, files[i]);
    entries.push_back(e);
  }
  // Validate the first file now so that a folder of non-NYU .h5 fails at open.
  RgbdFrame first;
  ReadH5Frame(entries.front().rgb_path, &first);
  SequenceDescription d;
  d.format = "nyu_h5";
  d.name = FolderName(dir);
  d.camera = PinholeCamera::NyuColorUndistorted();
  d.camera_source = "NYU colour camera without distortion (authors' preprocessing)";
  if (first.rgb.size() != cv::Size(d.camera.width(), d.camera.height())) {
    d.camera = d.camera.Resized(first.rgb.cols, first.rgb.rows);
    d.camera_source += ", rescaled to the file's size";
  }
  if (o.camera) {
    d.camera = ResolveOverride(*o.camera, first.rgb.size());
    d.camera_source = "given by the caller";
  }
  const PinholeCamera camera = d.camera;
  auto decode = [camera](const FrameEntry& e, RgbdFrame* f) {
    ReadH5Frame(e.rgb_path, f);
    CheckSameSize(f->rgb, {camera.width(), camera.height()}, e.rgb_path, "dataset 'rgb'");
    f->camera = camera;
  };
  return std::make_unique<EntrySequence>(std::move(d), std::move(entries), decode, std::nullopt);
}

}  // namespace s2d::readers
