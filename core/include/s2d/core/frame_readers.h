#pragma once
// Frame-level decoders behind the sequence readers (dataset.h), usable on their
// own: intrinsics files, raw NYU Kinect frames, KITTI LiDAR + calibration, SUN
// RGB-D depth. Every function throws s2d::Error naming the file on bad input.
// Formats and their units: docs/datasets.md.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <string>

#include "s2d/core/camera.h"
#include "s2d/core/rgbd_frame.h"

namespace s2d {

// ---- Intrinsics files ----------------------------------------------------
// s2d's own intrinsics.txt (also written by `s2d synth`): one line
// "fx fy cx cy width height [k1 k2 p1 p2 k3]", '#' comments and blank lines allowed.
PinholeCamera ReadIntrinsicsFile(const std::string& path);
void WriteIntrinsicsFile(const std::string& path, const PinholeCamera& camera);
// A 3x3 matrix file (camera-intrinsics.txt, intrinsics.K.txt): 9 numbers.
Eigen::Matrix3d ReadMatrix3x3File(const std::string& path);

// ---- Netpbm (PGM / PPM) --------------------------------------------------
// Binary P5 / P6 with maxval < 65536. 16-bit samples are big-endian by the
// standard; `little_endian` reads them the other way (raw NYU depth). Returns
// CV_8UC1/3 or CV_16UC1/3 (P6 channels in file order, i.e. RGB).
cv::Mat ReadNetpbm(const std::string& path, bool little_endian = false);

// Depth (CV_32F metres, 0 = none) of depth_camera seen from target: each
// pixel's point moves by target_from_depth and is projected with target's
// intrinsics (and distortion); nearest point wins. Returns target's size.
cv::Mat ProjectDepthIntoCamera(const cv::Mat& depth_m, const PinholeCamera& depth_camera,
                               const PinholeCamera& target,
                               const Eigen::Isometry3d& target_from_depth);

// ---- NYU Depth v2 raw (toolbox semantics) --------------------------------
// Raw depth PGM samples: 11-bit Kinect disparity, little-endian despite the header.
cv::Mat ReadNyuRawDisparity(const std::string& depth_pgm);  // CV_16U
// depth = 351.3 / (1092.5 - d), 2047 -> 0, clamped to [0, 10] m (toolbox
// depth_rel2depth_abs). CV_32F metres in the depth camera.
cv::Mat NyuDisparityToDepth(const cv::Mat& disparity);
constexpr int kNyuNoDisparity = 2047;
constexpr double kNyuMaxDepth = 10.0;  // m
// The Kinect depth camera of NYU (distorted), and the rigid transform from it
// to the colour camera (toolbox R, T with its sign convention resolved).
PinholeCamera NyuDepthCamera();
Eigen::Isometry3d NyuRgbFromDepth();
// Projects depth of the depth camera into PinholeCamera::NyuColor() (distorted):
// undistort depth pixels, transform, project with distortion, nearest point wins.
cv::Mat ProjectNyuDepthToRgb(const cv::Mat& depth_in_depth_cam_m);
// One raw frame: rgb from the PPM, depth projected into the colour camera,
// camera = NyuColor().
RgbdFrame ReadNyuRawFrame(const std::string& rgb_ppm, const std::string& depth_pgm);

// ---- KITTI ---------------------------------------------------------------
struct KittiCalibration {
  Eigen::Matrix<double, 3, 4> p2;  // rectified camera-2 projection
  Eigen::Matrix3d r0_rect = Eigen::Matrix3d::Identity();
  Eigen::Matrix<double, 3, 4> velo_to_cam;  // Tr_velo_to_cam (camera 0, unrectified)
};
// Object-benchmark calib/<n>.txt (P2, R0_rect, Tr_velo_to_cam) or odometry
// calib.txt (P2, Tr; R0_rect absent = identity).
KittiCalibration ReadKittiCalibration(const std::string& path);
// Velodyne scan: N x 4 CV_32F (x, y, z, reflectance). Size must be a multiple of 16 bytes.
cv::Mat ReadVelodyneBin(const std::string& path);
// Camera 2 intrinsics from P2 for an image of the given size.
PinholeCamera KittiCamera2(const KittiCalibration& calib, cv::Size image_size);
// LiDAR projected into camera 2: x = P2 * R0_rect * Tr_velo_to_cam * X, z > 0,
// inside the image, nearest point wins. CV_32F metres (camera-2 z), 0 = none.
cv::Mat ProjectLidarToCamera2(const cv::Mat& points, const KittiCalibration& calib,
                              cv::Size image_size);
// rgb from image_2, empty depth, sparse_depth from the scan, camera from P2.
RgbdFrame ReadKittiFrame(const std::string& image_png, const std::string& velodyne_bin,
                         const std::string& calib_txt);

// ---- SUN RGB-D -------------------------------------------------------------
// depth = ((d >> 3) | (d << 13)) & 0xFFFF, then / 1000. CV_32F metres, 0 = none.
cv::Mat ReadSunRgbdDepth(const std::string& depth_png);

}  // namespace s2d
