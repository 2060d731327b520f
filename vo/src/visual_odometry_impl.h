#pragma once
// Internal state of VisualOdometry, shared by the files that implement it:
//   map.cc            keyframes, landmarks, the local map and pose records
//   initializer.cc    the first map: from measured depth, or a two-view pair
//   tracker.cc        per-frame pose: projection search, P3P RANSAC, refinement
//   relocalizer.cc    recovering a lost frame against the whole map
//   local_mapping.cc  keyframe insertion, triangulation, culling, local BA
//   loop_closing.cc   a keyframe back at an old place: Sim(3) pose graph, merge
//   visual_odometry.cc  the per-frame driver and the public facade
#include <chrono>
#include <deque>
#include <functional>
#include <future>
#include <mutex>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "geometry.h"
#include "orb_features.h"
#include "place_index.h"
#include "pose_graph.h"
#include "s2d/core/timing.h"
#include "s2d/vo/visual_odometry.h"

namespace s2d {
namespace vo {

using Clock = SteadyClock;
using s2d::Median;
using s2d::MsSince;

constexpr double kDegToRad = M_PI / 180.0;

struct Frame {
  int index = -1;
  double timestamp = 0;
  vo::Features features;
  std::vector<int64_t> landmark_of;  // per keypoint, -1 = none
  Eigen::Isometry3d cam_from_world = Eigen::Isometry3d::Identity();
  cv::Mat rgb;    // owned copy (kept for keyframes)
  cv::Mat depth;  // metric depth given with this frame, may be empty
  cv::Mat gray;   // for optical flow into the next frame
  // Pixels (raw) of the map points this frame tracked, and their landmarks:
  // where optical flow starts in the next frame.
  std::vector<cv::Point2f> flow_px;
  std::vector<int64_t> flow_landmark;
};

struct KeyframeData {
  int id = 0;
  int segment = 0;
  Frame frame;
  int tracked = 0;  // landmarks tracked when inserted
  double depth_scale = 1;  // loop closings' scale corrections since it was published
};

struct Landmark {
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();
  cv::Mat descriptor;                             // 1 x 32
  std::vector<std::pair<int, int>> observations;  // (keyframe id, keypoint)
  int created_kf = 0;
  int segment = 0;
  int visible = 0;  // times it projected into a tracked frame
  int found = 0;    // times it was a pose inlier
  int stamp = -1;   // frame index of the last local-map query (dedup)
  // Back-projected from measured depth: one observation and its depth prior
  // fix it, so BA keeps it with a single observation.
  bool depth_anchored = false;
};

// A tracked frame's pose relative to its reference keyframe, so that BA moves it too.
struct PoseRecord {
  double timestamp = 0;
  int ref_kf = 0;
  Eigen::Isometry3d cam_from_ref = Eigen::Isometry3d::Identity();
};

// Snapshot of a local BA, solved on the tracking thread or on its own thread.
struct BaJob {
  vo::BaProblem problem;
  std::vector<int> kf_ids;
  std::vector<int64_t> landmark_ids;
  double ms = 0;
};

// Best and second-best descriptor distance over a candidate set: a match must
// pass the absolute distance cap and the ratio test against the runner-up.
struct BestTwoMatches {
  static constexpr int kNone = 1 << 20;
  int best = kNone, second = kNone, index = -1;
  void Offer(int distance, int candidate) {
    if (distance < best) {
      second = best;
      best = distance;
      index = candidate;
    } else if (distance < second) {
      second = distance;
    }
  }
  bool Accepted(int max_hamming, double ratio_test) const {
    return index >= 0 && best <= max_hamming && !(second < kNone && best >= ratio_test * second);
  }
};

}  // namespace vo

struct VisualOdometry::Impl {
  using Frame = vo::Frame;
  using KeyframeData = vo::KeyframeData;
  using Landmark = vo::Landmark;
  using PoseRecord = vo::PoseRecord;
  using BaJob = vo::BaJob;

  Impl(const PinholeCamera& cam, const VoConfig& cfg)
      : camera(cam), config(cfg), extractor(cam, cfg) {
    fx = camera.fx();
    fy = camera.fy();
    ransac.threshold_px = config.ransac_threshold_px;
    ransac.focal_px = 0.5 * (fx + fy);
    ransac.max_iterations = config.ransac_max_iterations;
    ransac.probability = config.ransac_probability;
    ransac.seed += static_cast<unsigned>(config.random_seed);
    reloc_ransac = ransac;
    reloc_ransac.max_iterations = config.reloc_ransac_iterations;
  }

  PinholeCamera camera;
  VoConfig config;
  vo::FeatureExtractor extractor;
  vo::RansacOptions ransac;
  vo::RansacOptions reloc_ransac;  // more hypotheses: relocalisation matches hold more outliers
  double fx = 1, fy = 1;

  mutable std::recursive_mutex mutex;
  std::function<void(const Keyframe&)> callback;

  // Map.
  std::vector<KeyframeData> keyframes;  // index = id
  std::unordered_map<int64_t, Landmark> landmarks;
  vo::PlaceIndex place_index;  // every keyframe's descriptors, by appearance
  int64_t next_landmark_id = 0;
  int segment = -1;  // current map segment (-1 = none yet)
  bool has_map = false;
  bool map_is_metric = false;  // scaled by measured depth

  // Initialisation.
  std::optional<Frame> init_ref;  // the first view of a two-view initialisation
  bool has_carry = false;  // re-initialisation: anchor the new segment here
  Eigen::Isometry3d carry_world_from_cam = Eigen::Isometry3d::Identity();
  double carry_median_depth = 0;
  MapScale map_scale = MapScale::kUnit;

  // Tracking.
  bool last_tracked = false;
  Frame last;
  std::optional<Eigen::Isometry3d> velocity;  // cur_from_prev, when the last two frames were tracked
  int last_inliers = 0;
  int repeats_since_last = 0;  // Track() calls given last's image again
  int consecutive_lost = 0;
  int frame_counter = 0;
  int query_stamp = 0;
  std::vector<PoseRecord> poses;
  // OldPlaceKeyframes of the newest keyframe, set once per keyframe (tracking
  // reads it every frame).
  std::vector<int> old_place_keyframes;
  // Frames without a pose while (re)initialising, localised once the map exists.
  struct PendingFrame {
    int index = 0;
    double timestamp = 0;
    vo::Features features;
  };
  std::deque<PendingFrame> pending;

  // Asynchronous BA.
  std::future<BaJob> ba_future;

  // Statistics.
  VoStatistics stats;
  std::vector<double> t_features, t_matching, t_pose, t_mapping, t_ba, t_total, t_tracking;


  // --- map (map.cc)
  std::vector<int> SegmentKeyframes(int count) const;
  double DepthAt(const cv::Mat& depth, const cv::KeyPoint& kp) const;
  // Keypoints of f that hold a live landmark.
  std::vector<int> MappedKeypoints(const Frame& f) const;
  void RemoveLandmark(int64_t id);
  Keyframe PublicKeyframe(const KeyframeData& kd) const;
  int AddKeyframe(Frame frame, int tracked);
  void RecordPose(const Frame& f, int ref_kf);
  // Squared reprojection error of keypoint kp of f in units of its pixel sigma
  // (coarse pyramid levels localise keypoints less precisely).
  double ErrorSq(const Frame& f, int kp, const Eigen::Isometry3d& cam_from_world,
                 const Eigen::Vector3d& x) const;
  // Depths (z > 0) of the landmarks frame f observes, in its camera.
  std::vector<double> LandmarkDepths(const Frame& f) const;
  double MedianSceneDepth(const Frame& f) const;
  // Landmarks of the recent keyframes of this segment plus those of the last
  // frame, of old_place_keyframes and of `also` (keyframe ids).
  std::vector<int64_t> LocalLandmarks(const Frame* extra, int num_kfs,
                                      const std::vector<int>& also = {});
  // Up to local_map_covisible keyframes, loop_min_gap or more older than kf,
  // that share landmarks with it: after a loop closure, the old place's map.
  // (Adding merely older covisible keyframes made tracking worse: their
  // landmarks disagree with the drifted recent ones until a loop corrects them.)
  std::vector<int> OldPlaceKeyframes(int kf) const;

  // --- initialisation (initializer.cc)
  TrackStatus NoPoseStatus() const;
  int CountDepthSamples(const Frame& f) const;
  vo::RelativePoseResult RelativePoseFromDepth(const std::vector<std::pair<int, int>>& matches,
                                               const std::vector<Eigen::Vector3d>& b1,
                                               const std::vector<Eigen::Vector3d>& b2,
                                               const Frame& cur) const;
  // Depth at keypoint kp when every pixel within init_depth_window_px agrees
  // within init_depth_max_step (0 = none).
  double StableDepthAt(const cv::Mat& depth, const cv::KeyPoint& kp) const;
  bool InitializeFromDepth(Frame& cur, TrackResult* result);
  void SetInitRef(Frame&& f);
  TrackStatus TryInitialize(Frame& cur, TrackResult* result);
  // Frames that went by without a pose while the map was being (re)initialised:
  // localise them against the new map (projection from a constant-velocity
  // guess, P3P RANSAC, refinement). Those that fail stay without a pose.
  void BackfillPending(int kf1, int kf2);

  // --- tracking (tracker.cc)
  // Projection-guided matching: per landmark, the best keypoint within `radius`.
  // Returns per keypoint the matched landmark (-1 none).
  std::vector<int64_t> SearchByProjection(const Frame& cur, const Eigen::Isometry3d& cam_from_world,
                                          const std::vector<int64_t>& ids, double radius,
                                          bool count_visible);
  // RANSAC P3P + motion-only refinement on the matches; keeps the inliers in
  // `match`. Returns the inlier count.
  // use_ransac false: *cam_from_world is the starting point; with
  // from_prediction its matches may hold gross outliers (a wide search window).
  int PoseFromMatches(const Frame& cur, std::vector<int64_t>* match, bool use_ransac,
                      Eigen::Isometry3d* cam_from_world, bool from_prediction = false,
                      int rounds = 2, const vo::RansacOptions* options = nullptr,
                      int min_inliers = 0, const vo::CentrePrior* prior = nullptr);
  // Full tracking of `cur` from an initial pose guess; true on success.
  // prior: the motion model's centre, for every refinement (null: none).
  // also_keyframes: keyframes whose landmarks join the local map searched.
  bool TrackWithGuess(Frame& cur, const Eigen::Isometry3d& guess, double radius, bool trust_guess,
                      TrackResult* result, const vo::CentrePrior* prior = nullptr,
                      const std::vector<int>& also_keyframes = {});
  // The constant-velocity prediction's centre with motion_prior_depth_ratio
  // of the last frame's median scene depth as sigma; empty when off or unknown.
  std::optional<vo::CentrePrior> MotionPrior(const Eigen::Isometry3d& predicted) const;
  // Optical flow of the last frame's tracked map points into cur, P3P, then
  // projection matching from that pose. *flow_only: ORB matching failed and
  // the pose rests on the flow alone (no keyframe from such a frame).
  bool TrackWithFlow(Frame& cur, TrackResult* result, bool* flow_only);
  // The tracked map points of a frame become its flow_px / flow_landmark.
  void SetFlowPoints(Frame& f) const;

  // --- relocalisation (relocalizer.cc)
  // Brute-force matching against recent keyframes (no prediction).
  bool Relocalize(Frame& cur, TrackResult* result);
  // A pose from the newest keyframe by five-point and shared landmarks; the
  // frame becomes a keyframe. True on success.
  bool Bridge(Frame& cur, TrackResult* result);
  // P3P on the descriptor matches of cur to keyframe kf's landmarks, then full
  // tracking from that pose.
  bool RelocalizeAgainst(int kf, const std::vector<std::pair<int, int>>& matches, Frame& cur,
                         TrackResult* result);

  // --- local mapping (local_mapping.cc)
  bool NeedKeyframe(const Frame& cur, int inliers) const;
  // Matches unassociated keypoints a of f to b of g near their epipolar lines
  // (repetitive textures defeat a global ratio test); one-to-one, best distance wins.
  std::vector<std::pair<int, int>> EpipolarMatches(const Frame& f, const Frame& g,
                                                   const std::vector<int>& a,
                                                   const std::vector<int>& b) const;
  // The depths new landmarks of f are searched for: its landmarks' 5th and
  // 95th percentiles widened by epipolar_depth_margin; 0, 0 (unbounded) when
  // it has fewer than min_scale_samples landmarks or the margin is 0.
  void EpipolarDepthRange(const Frame& f, double* z_near, double* z_far) const;
  // Keyframes to triangulate new landmarks with: among the newest
  // triangulation_window of the segment, those sharing the most landmarks with
  // cur and far enough from it for parallax.
  std::vector<int> TriangulationNeighbours(const Frame& cur) const;
  // The `count` keyframes of the segment sharing the most landmarks with keyframe kf.
  std::vector<int> CovisibleKeyframes(int kf, int count) const;
  // Projects landmarks `ids` into keyframe kf: each gains the keypoint it
  // lands on (descriptor and reprojection checked) or merges with the
  // landmark already there. Returns how many were fused.
  int FuseInto(const std::vector<int64_t>& ids, int kf);
  // Keeps the landmark with more observations and moves the other's to it,
  // when the kept point explains them all; false (nothing changed) otherwise.
  bool MergeLandmarks(int64_t a, int64_t b);
  // Whether keyframes f and g, triangulating the landmarks both see, put them
  // at the map's depth (median within triangulation_max_pair_scale_error).
  bool PairAgreesWithMap(const Frame& f, const Frame& g) const;
  void InsertKeyframe(Frame& cur, int inliers, TrackResult* result);
  // Measured depth priors of the observations of camera `c` (a keyframe with metric depth).
  // A keypoint on a depth edge reads the depth of the other surface: such
  // measurements disagree with the map by far more than its scale error.
  static bool DepthAgrees(double measured, double estimated);
  void AddDepthPriors(const Frame& f, int c, const std::vector<std::pair<int, int>>& kp_point,
                      vo::BaProblem* problem) const;
  // The window: the newest ba_window keyframes of the segment, the oldest
  // ba_fixed of them held fixed (gauge). Older keyframes that observe the
  // window's landmarks join as fixed cameras: their observations keep the
  // window's scale tied to the map instead of letting it float. Keyframes with
  // measured depth add depth priors.
  void StartLocalBa();
  // The BA problem of these keyframes (newest first; the oldest ba_fixed held
  // fixed, older observers of their landmarks added as fixed cameras).
  vo::BaJob MakeBaJob(const std::vector<int>& window) const;

  // record_time false: a BA outside the keyframe loop, not in the per-keyframe BA times.
  void ApplyBa(BaJob job, bool record_time = true);
  // BA over every keyframe of the segment (iterations 0: 2 x ba_iterations);
  // returns its milliseconds, 0 with under 2 keyframes.
  double GlobalBa(int iterations, bool record_time);
  // GlobalBa's problem with the focal scale free, solved and not applied; its
  // scale (0: under 2 keyframes or no usable solution).
  double FocalScale(int iterations) const;
  void PollBa();
  void WaitBa();

  // --- loop closing (loop_closing.cc)
  // Keyframe kf (the newest) against older keyframes of its segment that are
  // near its pose or alike in appearance and not tracked against: descriptor
  // matches, P3P and a guided search give its pose in the old map and the
  // scale between the two; a Sim(3) pose graph spreads that correction over
  // the keyframes in between, and the old landmarks merge with the new.
  // Returns the old keyframe's frame index when a loop closed, else -1.
  int CloseLoop(int kf);
  // Older keyframes of the segment that could show kf's place, best first.
  std::vector<int> LoopCandidates(int kf) const;
  // Corrects every keyframe, landmark and pose record of the segment from
  // the loop's Sim(3) of keyframe kf (the pose graph's other nodes follow).
  // loop_inliers: the matches that measured it (the loop edge's weight).
  bool CorrectLoop(int kf, int old_kf, const vo::Sim3& kf_world_from_cam, int loop_inliers);
  int SharedLandmarks(int a, int b) const;  // landmarks keyframes a and b both observe

  // --- per frame (visual_odometry.cc)
  TrackResult Track(const cv::Mat& image, double timestamp, const cv::Mat& metric_depth);
  TrackResult TrackRepeated(double timestamp, vo::Clock::time_point t_start);
};

}  // namespace s2d
