// Bounds on input (s2d/core/limits.h) and the readers that apply them: frames
// too large or too narrow, headers that claim more than the file holds,
// truncated JPEGs, colour files given as depth, impossible intrinsics, and
// temporary files left by a killed writer.
#include <H5Cpp.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>

#include "s2d/core/dataset.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/frame_readers.h"
#include "s2d/core/image_io.h"
#include "s2d/core/limits.h"
#include "testing/testing.h"

namespace fs = std::filesystem;

namespace s2d {
namespace {

using testing::MakeTempDir;
using testing::SharedData;

template <class F>
std::string ErrorOf(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no s2d::Error)";
}

#define EXPECT_HAS(text, part) EXPECT_NE((text).find(part), std::string::npos) << (text)

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

TEST(FrameSize, LimitsOnSidesPixelsAndAspect) {
  EXPECT_NO_THROW(CheckFrameSize(640, 480, "x"));
  EXPECT_NO_THROW(CheckFrameSize(1242, 375, "x"));  // KITTI
  EXPECT_HAS(ErrorOf([] { CheckFrameSize(1, 480, "a.png"); }), "a.png: 1x480 frame has aspect");
  EXPECT_HAS(ErrorOf([] { CheckFrameSize(20000, 2000, "a.png"); }), "16384 px a side");
  EXPECT_HAS(ErrorOf([] { CheckFrameSize(16000, 16000, "a.png"); }), "pixels");
  EXPECT_HAS(ErrorOf([] { CheckFrameSize(0, 5, "a.png"); }), "empty");
  EXPECT_NO_THROW(CheckFrameSize(16, 16, "x"));
  EXPECT_HAS(ErrorOf([] { CheckFrameSize(1, 1, "a.png"); }),
             "a.png: 1x1 frame is too small (minimum 16 px a side)");
  EXPECT_HAS(ErrorOf([] { CheckFrameSize(200, 15, "a.png"); }), "too small");
}

// A 1x1 colour or depth file is a wrong file, not a frame: the readers say so,
// naming the file and the minimum, instead of passing it on to an empty map.
TEST(FrameSize, TinyColourAndDepthFilesAreErrorsNamingTheMinimum) {
  const std::string dir = MakeTempDir();
  const std::string rgb = dir + "/rgb.png", depth = dir + "/depth.png", ok = dir + "/ok.png";
  ASSERT_TRUE(cv::imwrite(rgb, cv::Mat(1, 1, CV_8UC3, cv::Scalar::all(90))));
  ASSERT_TRUE(cv::imwrite(depth, cv::Mat(1, 1, CV_16UC1, cv::Scalar(1000))));
  ASSERT_TRUE(cv::imwrite(ok, cv::Mat(16, 16, CV_16UC1, cv::Scalar(1000))));
  EXPECT_HAS(ErrorOf([&] { ReadRgb(rgb); }), rgb + ": 1x1 frame is too small (minimum 16 px a side)");
  EXPECT_HAS(ErrorOf([&] { ReadDepth16(depth, 1000); }), depth + ": 1x1 frame is too small");
  EXPECT_EQ(ReadDepth16(ok, 1000).size(), cv::Size(16, 16));
}

TEST(ThreadCount, CappedWithWarningNotPassedOn) {
  EXPECT_EQ(CapThreadCount(2, "t"), 2);
  const int cap = CapThreadCount(100000, "t");
  EXPECT_LT(cap, 100000);
  EXPECT_GE(cap, 1);
  EXPECT_HAS(ErrorOf([] { CapThreadCount(0, "densify.num_threads"); }), "densify.num_threads = 0");
}

// A PPM header claiming 100000x100000 (30 GB) in a 20-byte file fails at the
// header, before any allocation, naming the file.
TEST(ImageHeaders, HugeOrOverclaimingNetpbmFailsBeforeAllocating) {
  const std::string dir = MakeTempDir();
  const std::string huge = dir + "/huge.ppm", claim = dir + "/claim.pgm";
  WriteBytes(huge, "P6\n100000 100000\n255\n0123456789");
  WriteBytes(claim, "P5\n4000 3000\n65535\n0123456789");
  const auto start = std::chrono::steady_clock::now();
  EXPECT_HAS(ErrorOf([&] { ReadRgb(huge); }), huge + ": 100000x100000 frame is too large");
  EXPECT_HAS(ErrorOf([&] { ReadNetpbm(huge); }), huge);
  const std::string e = ErrorOf([&] { ReadNetpbm(claim); });
  EXPECT_HAS(e, claim + ": truncated: the PGM/PPM header claims 4000x3000 (24000000 bytes");
  EXPECT_HAS(ErrorOf([&] { ReadDepth16(claim, 1000); }), "truncated");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1.0);
}

// A comment before the magic number hid the header from the size checks, and
// std::stoi read the width "1P5" as 1: a 1x640 frame came back (found by the
// image fuzzer; input in the regression corpus). The magic must open the file.
TEST(ImageHeaders, NetpbmMagicMustOpenTheFile) {
  const std::string dir = MakeTempDir();
  const std::string comment_first = dir + "/comment_first.ppm";
  WriteBytes(comment_first, "#\nP6\n1P5 640 480\n" + std::string(3840, '\x07'));
  EXPECT_HAS(ErrorOf([&] { ReadNetpbm(comment_first); }),
             comment_first + ": not a binary PGM/PPM file (expected P5 or P6)");
  const std::string narrow = dir + "/narrow.pgm";
  WriteBytes(narrow, "P5\n1 640\n255\n" + std::string(640, '\x07'));
  EXPECT_HAS(ErrorOf([&] { ReadNetpbm(narrow); }), narrow + ": 1x640 frame has aspect ratio 640");
  const std::string ok = dir + "/ok.pgm";
  WriteBytes(ok, "P5\n# a comment after the magic is fine\n32 24\n255\n" + std::string(768, '\x07'));
  EXPECT_EQ(ReadNetpbm(ok).size(), cv::Size(32, 24));
}

TEST(ImageHeaders, PngTooNarrowOrWithHugeHeaderFailsNamingTheFile) {
  const std::string dir = MakeTempDir();
  const std::string narrow = dir + "/narrow.png";
  ASSERT_TRUE(cv::imwrite(narrow, cv::Mat(480, 1, CV_8UC3, cv::Scalar::all(9))));
  EXPECT_HAS(ErrorOf([&] { ReadRgb(narrow); }), narrow + ": 1x480 frame has aspect ratio 480");
  // IHDR claiming 100000 x 100000: stopped at the header (OpenCV's own limit
  // message names no file).
  std::string bytes = ReadBytes(SharedData("single_frames/TUM_color.png"));
  for (int i : {16, 20}) {
    bytes[i] = 0, bytes[i + 1] = 1, bytes[i + 2] = char(0x86), bytes[i + 3] = char(0xA0);
  }
  const std::string huge = dir + "/huge.png";
  WriteBytes(huge, bytes);
  EXPECT_HAS(ErrorOf([&] { ReadRgb(huge); }), huge + ": 100000x100000 frame is too large");
}

// A minimal greyscale TIFF with one strip of `pixels` bytes (cut short when
// fewer than width*height), little- or big-endian.
std::string MinimalTiff(bool little, uint32_t width, uint32_t height, uint16_t compression,
                        const std::string& pixels) {
  std::string out;
  auto put = [&](uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out.push_back(char(v >> (8 * (little ? i : n - 1 - i))));
  };
  out += little ? "II" : "MM";
  put(42, 2);
  put(8, 4);  // the IFD follows the header
  const int entries = 8;
  const uint32_t data_offset = 8 + 2 + 12 * entries + 4;
  put(entries, 2);
  auto entry = [&](uint16_t tag, uint16_t type, uint32_t value) {
    put(tag, 2), put(type, 2), put(1, 4);
    put(value, type == 3 ? 2 : 4);
    if (type == 3) put(0, 2);  // a SHORT is left-justified in its 4-byte field
  };
  entry(256, 4, width);
  entry(257, 4, height);
  entry(258, 3, 8);            // bits per sample
  entry(259, 3, compression);  // 1 = none
  entry(262, 3, 1);            // photometric: black is zero
  entry(273, 4, data_offset);  // strip offset
  entry(278, 4, height);       // rows per strip
  entry(279, 4, uint32_t(width * height));
  put(0, 4);  // no next IFD
  return out + pixels;
}

// A TIFF header claiming 8000x6000 uncompressed samples in a 190-byte file
// fails at the header, before OpenCV allocates the frame, naming the file.
TEST(ImageHeaders, TiffClaimingMoreThanTheFileFailsBeforeAllocating) {
  const std::string dir = MakeTempDir();
  for (bool little : {true, false}) {
    const std::string tag = little ? "le" : "be";
    // Whole, it decodes: the parse agrees with libtiff in both byte orders.
    const std::string whole = dir + "/whole_" + tag + ".tif";
    WriteBytes(whole, MinimalTiff(little, 20, 16, 1, std::string(20 * 16, char(77))));
    const cv::Mat grey = ReadImageFile(whole, cv::IMREAD_UNCHANGED, "image");
    EXPECT_EQ(grey.size(), cv::Size(20, 16)) << tag;
    EXPECT_EQ(grey.at<uint8_t>(15, 19), 77) << tag;
    EXPECT_EQ(CheckImageFile(whole).value().channels, 1);

    const std::string claim = dir + "/claim_" + tag + ".tif";
    WriteBytes(claim, MinimalTiff(little, 8000, 6000, 1, std::string(80, char(1))));
    const auto start = std::chrono::steady_clock::now();
    EXPECT_HAS(ErrorOf([&] { ReadRgb(claim); }),
               claim +
                   ": truncated: the TIFF header claims 8000x6000 uncompressed (48000000 "
                   "bytes of samples) but the file holds 190");
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 1.0);

    const std::string huge = dir + "/huge_" + tag + ".tif";
    WriteBytes(huge, MinimalTiff(little, 100000, 100000, 5, std::string(80, char(1))));
    EXPECT_HAS(ErrorOf([&] { ReadRgb(huge); }), huge + ": 100000x100000 frame is too large");
  }
  // OpenCV's own TIFFs (compressed) read as before.
  const std::string written = dir + "/written.tif";
  ASSERT_TRUE(cv::imwrite(written, cv::Mat(48, 64, CV_8UC3, cv::Scalar(10, 20, 30))));
  EXPECT_EQ(ReadRgb(written).size(), cv::Size(64, 48));
  const std::string bad_ifd = dir + "/bad_ifd.tif";
  WriteBytes(bad_ifd, std::string("II*\0\xff\xff\xff\x7f", 8));
  EXPECT_HAS(ErrorOf([&] { ReadRgb(bad_ifd); }), bad_ifd + ": corrupt TIFF");
  // An 8-byte LONG8 value (BigTIFF's type) in a classic TIFF's 4-byte field
  // was read inline, past the entry (found by the image fuzzer under ASan;
  // input in the regression corpus): the width came from the next entry's bytes.
  for (bool little : {true, false}) {
    std::string bytes = MinimalTiff(little, 20, 16, 1, std::string(20 * 16, char(77)));
    bytes[10 + 2 + (little ? 0 : 1)] = 16;  // type of the first entry, ImageWidth
    const std::string long8 = dir + (little ? "/long8_le.tif" : "/long8_be.tif");
    WriteBytes(long8, bytes);
    EXPECT_HAS(ErrorOf([&] { CheckImageFile(long8); }),
               long8 + ": corrupt TIFF: no image width or length");
  }
}

TEST(ImageHeaders, TruncatedJpegIsAnError) {
  const std::string jpg = SharedData("single_frames/SUN_color.jpg");
  EXPECT_EQ(ReadRgb(jpg).channels(), 3);
  const std::string bytes = ReadBytes(jpg);
  const std::string cut = MakeTempDir() + "/cut.jpg";
  WriteBytes(cut, bytes.substr(0, bytes.size() / 3));
  EXPECT_HAS(ErrorOf([&] { ReadRgb(cut); }), cut + ": truncated JPEG");
}

TEST(DepthImages, ColourSixteenBitPngAndBadScaleAreErrors) {
  const std::string dir = MakeTempDir();
  const std::string rgb16 = dir + "/rgb16.png";
  ASSERT_TRUE(cv::imwrite(rgb16, cv::Mat(48, 64, CV_16UC3, cv::Scalar::all(1000))));
  EXPECT_HAS(ErrorOf([&] { ReadDepth16(rgb16, 1000); }),
             rgb16 + ": depth image is not 16-bit single channel (it has 3 channel(s)");
  const std::string depth = SharedData("single_frames/TUM_depth.png");
  EXPECT_EQ(ReadDepth16(depth, 5000).type(), CV_32F);
  for (double scale : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    EXPECT_HAS(ErrorOf([&] { ReadDepth16(depth, scale); }), "must be finite and > 0");
  }
}

TEST(Intrinsics, NonFiniteTinyNegativeOrFarOffCentreAreErrors) {
  const std::string dir = MakeTempDir();
  const std::string file = dir + "/intrinsics.txt";
  for (const char* line : {"nan nan nan nan 640 480", "-500 500 320 240 640 480",
                           "1e-30 1e-30 320 240 640 480", "500 500 1e30 240 640 480",
                           "500 500 320 240 640 480 nan 0 0 0 0"}) {
    WriteBytes(file, std::string(line) + "\n");
    EXPECT_HAS(ErrorOf([&] { ReadIntrinsicsFile(file); }), file + ":1: intrinsics ") << line;
  }
  WriteBytes(file, "481.2 -480 319.5 239.5 640 480\n");  // ICL-NUIM's negative fy is fine
  EXPECT_DOUBLE_EQ(ReadIntrinsicsFile(file).fy(), -480);
  const std::string k = dir + "/K.txt";
  WriteBytes(k, "nan 0 1\n0 1 1\n0 0 1\n");
  EXPECT_HAS(ErrorOf([&] { ReadMatrix3x3File(k); }), k);
  WriteBytes(k, "-5 0 1\n0 1 1\n0 0 1\n");
  EXPECT_HAS(ErrorOf([&] { ReadMatrix3x3File(k); }), k + ": intrinsics fx = -5");
}

// A folder of images whose intrinsics.txt is fine but the caller's camera is not.
TEST(Intrinsics, CallerCameraIsCheckedWhereTheSequenceOpens) {
  SequenceOptions o;
  o.camera = PinholeCamera(std::nan(""), 500, 320, 240, 0, 0);
  EXPECT_HAS(ErrorOf([&] { OpenSequence(SharedData("nyu_five"), o); }), "intrinsics fx = nan");
  o.camera = PinholeCamera(500, 500, 1e30, 240, 0, 0);
  EXPECT_HAS(ErrorOf([&] { OpenSequence(SharedData("nyu_five"), o); }), "cx = 1e+30");
  // A given camera is used or rejected: fx = 0 once meant "none given" and fell
  // back silently to the folder's intrinsics.
  o.camera = PinholeCamera(0, 0, 320, 240, 0, 0);
  EXPECT_HAS(ErrorOf([&] { OpenSequence(SharedData("nyu_five"), o); }),
             "(given by the caller): intrinsics fx = 0: must be > 0");
  o.camera.reset();
  EXPECT_EQ(OpenSequence(SharedData("nyu_five"), o)->CameraSource(),
            OpenSequence(SharedData("nyu_five"))->CameraSource());
}

TEST(Intrinsics, KittiP2OfNanIsAnError) {
  const std::string dir = MakeTempDir();
  const std::string calib = dir + "/000000.txt";
  std::string text = ReadBytes(SharedData("kitti_three/calib/000000.txt"));
  const size_t p2 = text.find("P2: ");
  ASSERT_NE(p2, std::string::npos);
  text.replace(p2 + 4, text.find(' ', p2 + 4) - (p2 + 4), "nan");
  WriteBytes(calib, text);
  EXPECT_HAS(ErrorOf([&] { ReadKittiCalibration(calib); }), calib + ": P2");
}

// Found by fuzzing: a point whose projection overflowed (inf / inf = NaN,
// lround(NaN) landed on pixel 0) came back as an inf depth.
TEST(Velodyne, NonFinitePointsAreAnErrorAndHugeOnesAreDropped) {
  const std::string dir = MakeTempDir();
  const std::string scan = dir + "/000000.bin";
  const float nan_point[8] = {std::nanf(""), 1, 1, 0, 10, 0, 0, 0};
  WriteBytes(scan, std::string(reinterpret_cast<const char*>(nan_point), sizeof(nan_point)));
  EXPECT_HAS(ErrorOf([&] { ReadVelodyneBin(scan); }), scan + ": 1 of 2 points have a non-finite");
  KittiCalibration calib = ReadKittiCalibration(SharedData("kitti_three/calib/000000.txt"));
  cv::Mat points = (cv::Mat_<float>(3, 4) << 1.7e38f, -2.f, 1988943.f, 0.f,  //
                    3e38f, 3e38f, 3e38f, 0.f,                                 //
                    10.f, 0.f, 0.f, 0.f);  // 10 m ahead: projects into the image
  const cv::Mat depth = ProjectLidarToCamera2(points, calib, {1242, 375});
  int valid = 0;
  for (int r = 0; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      const float d = depth.at<float>(r, c);
      ASSERT_TRUE(std::isfinite(d)) << r << "," << c;
      valid += d > 0;
    }
  }
  EXPECT_EQ(valid, 1);
}

void WriteH5(const std::string& path, const H5::PredType& depth_type, double depth_value) {
  H5::H5File file(path, H5F_ACC_TRUNC);
  const hsize_t rgb_dims[3] = {3, 48, 64}, depth_dims[2] = {48, 64};
  std::vector<uint8_t> rgb(3 * 48 * 64, 7);
  file.createDataSet("rgb", H5::PredType::NATIVE_UINT8, H5::DataSpace(3, rgb_dims))
      .write(rgb.data(), H5::PredType::NATIVE_UINT8);
  std::vector<double> depth(48 * 64, 2.5);
  depth[100] = depth_value;
  file.createDataSet("depth", depth_type, H5::DataSpace(2, depth_dims))
      .write(depth.data(), H5::PredType::NATIVE_DOUBLE);
}

TEST(NyuH5Limits, Float64DepthAndDepthBeyond100mAreErrors) {
  const std::string dir = MakeTempDir();
  const std::string path = dir + "/00001.h5";
  WriteH5(path, H5::PredType::NATIVE_FLOAT, 2.5);
  EXPECT_FLOAT_EQ(OpenSequence(dir)->Frame(0).depth.at<float>(1, 36), 2.5f);
  WriteH5(path, H5::PredType::NATIVE_DOUBLE, 2.5);
  EXPECT_HAS(ErrorOf([&] { OpenSequence(dir); }), path + ": dataset 'depth' is not float32");
  WriteH5(path, H5::PredType::NATIVE_FLOAT, 1e20);
  EXPECT_HAS(ErrorOf([&] { OpenSequence(dir); }), path + ": dataset 'depth' has 1 pixels beyond 100 m");
}

// A writer killed between writing its temporary file and the rename leaves
// "<stem>.tmp<pid>_<n><ext>"; the next writer into that folder removes it,
// and leaves the temporary files of a writer that still runs alone.
TEST(AtomicWriteLeftovers, RemovedByTheNextRun) {
  const std::string dir = MakeTempDir();
  const pid_t child = fork();
  if (child == 0) _exit(0);
  ASSERT_GT(child, 0);
  waitpid(child, nullptr, 0);  // a pid that no longer runs
  const std::string stale = dir + "/map.tmp" + std::to_string(child) + "_3.ply";
  const std::string live = dir + "/map.tmp" + std::to_string(getppid()) + "_0.ply";
  const std::string other = dir + "/notes.tmp.txt";
  for (const std::string& p : {stale, live, other}) WriteBytes(p, "x");
  AtomicWriteText(dir + "/map.ply", "ply\n");
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(live));
  EXPECT_TRUE(fs::exists(other));
  EXPECT_EQ(ReadBytes(dir + "/map.ply"), "ply\n");
}

}  // namespace
}  // namespace s2d
