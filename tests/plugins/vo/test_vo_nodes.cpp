// SPDX-License-Identifier: Apache-2.0
// Harness tests of the vo.* nodes: synthetic downward-camera frames rendered from a real ground
// texture (../shared/data/textures, or a procedural pattern when absent) with a known body motion,
// pushed through the node chain image -> flow (px) -> flow (m) -> displacement -> pose.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/core/persistence.hpp>
#include <opencv2/imgproc.hpp>

#include "furrow/messages.hpp"
#include "furrow/testing.hpp"
#include "vo/arc_motion_node.hpp"
#include "vo/camera_fusion_node.hpp"
#include "vo/ground_projection_node.hpp"
#include "vo/icr_node.hpp"
#include "vo/klt_node.hpp"
#include "vo/odometry_node.hpp"
#include "vo/opencv_baseline_node.hpp"
#include "vo/phase_correlation_node.hpp"
#include "vo/rigid_motion_node.hpp"
#include "vo_test_images.hpp"

namespace furrow::vo {
namespace {

using furrow::testing::NodeHarness;
constexpr Timestamp kFrameNs = 33'333'333;  // 30 fps

// A downward camera 0.6 m above the ground, `kAhead` m ahead of the axle, image top forward,
// f = 300 px at 320x240: 2 mm per pixel, like the texture's texels.
constexpr double kHeight = 0.6, kAhead = 0.75, kF = 300.0;
constexpr int kW = 320, kH = 240;
constexpr double kTexel = 0.002;  // m per texture pixel

struct Ground {
  cv::Mat texture;     // CV_8U
  cv::Point2d origin;  // world position of texel (0, 0), m
};

Ground make_ground() {
  Ground g;
  const auto path = ::furrow::test::shared_data_dir() / "textures" / "gravel.png";
  if (std::filesystem::exists(path)) g.texture = test::load_texture("gravel.png");
  if (g.texture.empty()) {  // procedural fallback: blurred seeded noise
    cv::Mat n(512, 512, CV_32F);
    cv::RNG rng(7);
    rng.fill(n, cv::RNG::UNIFORM, 0.0, 255.0);
    cv::GaussianBlur(n, n, cv::Size(0, 0), 1.5);
    cv::normalize(n, n, 0, 255, cv::NORM_MINMAX);
    n.convertTo(g.texture, CV_8U);
  }
  g.origin = cv::Point2d(0.1, -0.512);
  return g;
}

// The frame the camera sees with the body at world pose (x, y, theta).
cv::Mat render(const Ground& g, double x, double y, double theta, cv::Size size = {kW, kH}) {
  cv::Mat mx(size, CV_32F), my(size, CV_32F);
  const double c = std::cos(theta), s = std::sin(theta);
  const double f = kF * size.width / kW, cx = 0.5 * size.width, cy = 0.5 * size.height;
  for (int v = 0; v < size.height; ++v) {
    for (int u = 0; u < size.width; ++u) {
      const double bx = kAhead - (v - cy) * kHeight / f;  // image top = forward
      const double by = -(u - cx) * kHeight / f;          // image right = vehicle right
      const double wx = x + c * bx - s * by, wy = y + s * bx + c * by;
      mx.at<float>(v, u) = static_cast<float>((wx - g.origin.x) / kTexel);
      my.at<float>(v, u) = static_cast<float>((wy - g.origin.y) / kTexel);
    }
  }
  cv::Mat out;
  cv::remap(g.texture, out, mx, my, cv::INTER_CUBIC, cv::BORDER_REFLECT_101);
  return out;
}

msg::ImageFrame frame(const cv::Mat& img, std::int64_t index = 0) {
  return msg::ImageFrame{"down", index, img};
}

// The test camera's calibration file (320x240, f = 300 px), as a dataset would carry it; the
// projection node scales it to the image size it sees.
std::string calibration_file() {
  static const std::string path = [] {
    const auto file = std::filesystem::temp_directory_path() / "furrow_vo_nodes_down.yaml";
    cv::FileStorage fs(file.string(), cv::FileStorage::WRITE);
    fs << "image_width" << kW << "image_height" << kH;
    fs << "camera_matrix" << cv::Mat(cv::Matx33d(kF, 0, 0.5 * kW, 0, kF, 0.5 * kH, 0, 0, 1));
    fs << "distortion_coefficients" << cv::Mat::zeros(1, 5, CV_64F);
    return file.string();
  }();
  return path;
}

std::string projection_params() {
  return "{model: pinhole, calibration: \"" + calibration_file() +
         "\", height: 0.6, ahead: 0.75}";
}

// Runs one node over `in` packets (all pushed on `port`), returns what it emitted on `out`.
template <class N, class TIn, class TOut>
std::vector<Packet> run_node(const std::string& params, const Input<TIn>& port,
                             const std::vector<Packet>& in, const Output<TOut>& out,
                             std::map<std::string, std::int64_t>* counters = nullptr) {
  NodeHarness<N> h(params);
  EXPECT_TRUE(h.open());
  for (const Packet& p : in) h.push(port, p);
  const Status s = h.run();
  EXPECT_TRUE(s) << s.message();
  EXPECT_TRUE(h.close());
  if (counters) *counters = h.counters();
  return h.outputs(out);
}

struct Pose {
  double x, y, theta;
};

// Body poses along an arc: per frame ds forward and dtheta (constant curvature).
std::vector<Pose> arc_path(int frames, double ds, double dtheta) {
  std::vector<Pose> p{{0, 0, 0}};
  for (int i = 1; i < frames; ++i) {
    const Pose& a = p.back();
    const double mid = a.theta + 0.5 * dtheta;
    const double chord = std::abs(dtheta) < 1e-12 ? ds : 2.0 * ds / dtheta * std::sin(0.5 * dtheta);
    p.push_back({a.x + chord * std::cos(mid), a.y + chord * std::sin(mid), a.theta + dtheta});
  }
  return p;
}

std::vector<Packet> frames_for(const Ground& g, const std::vector<Pose>& path) {
  std::vector<Packet> v;
  for (std::size_t i = 0; i < path.size(); ++i) {
    v.push_back(Packet::make(static_cast<Timestamp>(i + 1) * kFrameNs,
                             frame(render(g, path[i].x, path[i].y, path[i].theta),
                                   static_cast<std::int64_t>(i))));
  }
  return v;
}

// Body displacement between consecutive path poses (body(k) in body(k-1)).
Pose relative(const Pose& a, const Pose& b) {
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  const double dx = b.x - a.x, dy = b.y - a.y;
  return {c * dx + s * dy, -s * dx + c * dy, b.theta - a.theta};
}

void expect_finite(const msg::GroundDisplacement& d) {
  EXPECT_TRUE(std::isfinite(d.dx) && std::isfinite(d.dy) && std::isfinite(d.dtheta) &&
              std::isfinite(d.var_dx) && std::isfinite(d.var_dy) && std::isfinite(d.var_dtheta) &&
              std::isfinite(d.confidence));
}

void expect_finite(const msg::Pose2D& p) {
  EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta));
  EXPECT_TRUE(p.covariance.allFinite());
}

// The image chain up to displacements for a method: "icr", "rigid" (KLT), "arc" (phase) or
// "baseline" (vo.opencv_baseline + least-squares rigid fit, as graphs/vo_opencv_baseline.yaml).
std::vector<Packet> displacements(const std::string& method, const std::vector<Packet>& frames) {
  std::vector<Packet> flow =
      method == "arc"
          ? run_node<PhaseCorrelationNode>("{subpixel: sinc}", PhaseCorrelationNode::kImage, frames,
                                           PhaseCorrelationNode::kFlow)
      : method == "baseline"
          ? run_node<OpenCvBaselineNode>("", OpenCvBaselineNode::kImage, frames,
                                         OpenCvBaselineNode::kFlow)
          : run_node<KltNode>("", KltNode::kImage, frames, KltNode::kFlow);
  const std::vector<Packet> ground =
      run_node<GroundProjectionNode>(projection_params(), GroundProjectionNode::kFlowIn, flow,
                                     GroundProjectionNode::kFlowOut);
  if (method == "icr") {
    return run_node<IcrNode>("", IcrNode::kFlow, ground, IcrNode::kDisplacement);
  }
  if (method == "rigid") {
    return run_node<RigidMotionNode>("", RigidMotionNode::kFlow, ground,
                                     RigidMotionNode::kDisplacement);
  }
  if (method == "baseline") {
    return run_node<RigidMotionNode>("{inlier_threshold: 0.05}", RigidMotionNode::kFlow, ground,
                                     RigidMotionNode::kDisplacement);
  }
  return run_node<ArcMotionNode>("", ArcMotionNode::kFlow, ground, ArcMotionNode::kDisplacement);
}

class ChainTest : public ::testing::TestWithParam<const char*> {};

TEST_P(ChainTest, RecoversKnownArcMotionInMetres) {
  const Ground g = make_ground();
  const double ds = 0.012, dtheta = 0.006;  // 36 cm/s, 10 deg/s at 30 fps
  const std::vector<Pose> path = arc_path(16, ds, dtheta);
  const std::vector<Packet> d = displacements(GetParam(), frames_for(g, path));
  ASSERT_EQ(d.size(), path.size());
  // The first frame starts the sequence: no motion, no confidence.
  EXPECT_EQ(d[0].get<msg::GroundDisplacement>().confidence, 0.0);
  // Phase correlation measures translation only; the frame's rotation blurs its peak. The
  // baseline (the plain OpenCV script, a reference rather than one of ours) is held to the same
  // 0.25 px: on the procedural fallback texture (no ../shared/data) one frame is 0.26 mm off.
  const std::string method = GetParam();
  const double tol_xy = method == "arc" || method == "baseline" ? 5e-4 : 2e-4;  // m (0.25 / 0.1 px)
  const double tol_th = std::string(GetParam()) == "arc" ? 1e-3 : 5e-4;  // rad
  for (std::size_t i = 1; i < d.size(); ++i) {
    const auto& m = d[i].get<msg::GroundDisplacement>();
    expect_finite(m);
    const Pose truth = relative(path[i - 1], path[i]);
    EXPECT_GT(m.confidence, 0.2) << i;
    EXPECT_NEAR(m.dx, truth.x, tol_xy) << GetParam() << " frame " << i;
    EXPECT_NEAR(m.dy, truth.y, tol_xy) << GetParam() << " frame " << i;
    EXPECT_NEAR(m.dtheta, truth.theta, tol_th) << GetParam() << " frame " << i;
    EXPECT_GT(m.var_dx, 0.0);
    EXPECT_GT(m.var_dtheta, 0.0);
  }
  // Integrated: final pose against the path.
  const std::vector<Packet> poses =
      run_node<OdometryNode>("", OdometryNode::kDisplacement, d, OdometryNode::kPose);
  ASSERT_EQ(poses.size(), d.size());
  const auto& last = poses.back().get<msg::Pose2D>();
  expect_finite(last);
  const double dist = ds * (path.size() - 1);
  EXPECT_LT(std::hypot(last.x - path.back().x, last.y - path.back().y), 0.01 * dist) << GetParam();
  EXPECT_NEAR(last.theta, path.back().theta, 0.1 * dtheta * (path.size() - 1)) << GetParam();
  EXPECT_GT(last.covariance(0, 0), 0.0);
}

TEST_P(ChainTest, StraightDrivingGivesNoRotation) {
  const Ground g = make_ground();
  const std::vector<Pose> path = arc_path(10, 0.015, 0.0);
  const std::vector<Packet> d = displacements(GetParam(), frames_for(g, path));
  ASSERT_EQ(d.size(), path.size());
  for (std::size_t i = 1; i < d.size(); ++i) {
    const auto& m = d[i].get<msg::GroundDisplacement>();
    EXPECT_NEAR(m.dx, 0.015, 3e-4) << GetParam() << " " << i;
    EXPECT_NEAR(m.dy, 0.0, 3e-4) << GetParam() << " " << i;
    EXPECT_NEAR(m.dtheta, 0.0, 5e-4) << GetParam() << " " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Methods, ChainTest, ::testing::Values("icr", "rigid", "arc", "baseline"));

TEST(VoNodes, UniformFramesGiveZeroMotionZeroConfidenceNoNaN) {
  std::vector<Packet> frames;
  for (int i = 0; i < 5; ++i) {
    frames.push_back(Packet::make((i + 1) * kFrameNs,
                                  frame(cv::Mat(kH, kW, CV_8UC1, cv::Scalar(i == 2 ? 0 : 128)))));
  }
  frames.push_back(Packet::make(6 * kFrameNs, frame(cv::Mat())));  // empty frame
  for (const char* method : {"icr", "rigid", "arc"}) {
    const std::vector<Packet> d = displacements(method, frames);
    ASSERT_EQ(d.size(), frames.size()) << method;
    for (const Packet& p : d) {
      const auto& m = p.get<msg::GroundDisplacement>();
      expect_finite(m);
      EXPECT_EQ(m.confidence, 0.0) << method;
      EXPECT_EQ(m.dx, 0.0);
      EXPECT_EQ(m.dtheta, 0.0);
    }
    std::map<std::string, std::int64_t> counters;
    const std::vector<Packet> poses = run_node<OdometryNode>(
        "{initial_pose: [1, 2, 0.5]}", OdometryNode::kDisplacement, d, OdometryNode::kPose,
        &counters);
    ASSERT_EQ(poses.size(), d.size());
    for (const Packet& p : poses) {
      const auto& pose = p.get<msg::Pose2D>();
      expect_finite(pose);
      EXPECT_EQ(pose.x, 1.0);
      EXPECT_EQ(pose.y, 2.0);
      EXPECT_EQ(pose.theta, 0.5);
    }
    EXPECT_TRUE(poses.back().get<msg::Pose2D>().degraded);
    EXPECT_EQ(counters["zero_confidence"], static_cast<std::int64_t>(d.size()));
  }
}

TEST(VoNodes, NaNFramesNeverGiveNaN) {
  cv::Mat nan_img(kH, kW, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  std::vector<Packet> frames;
  for (int i = 0; i < 3; ++i) frames.push_back(Packet::make((i + 1) * kFrameNs, frame(nan_img)));
  const std::vector<Packet> d = displacements("arc", frames);
  ASSERT_EQ(d.size(), 3u);
  for (const Packet& p : d) {
    expect_finite(p.get<msg::GroundDisplacement>());
    EXPECT_EQ(p.get<msg::GroundDisplacement>().confidence, 0.0);
  }
}

// ---- Context::degraded: every node says why it gave no usable output -------------------------

using Degraded = std::map<std::string, std::int64_t>;

// Runs one node over `in` and returns its degraded() reasons.
template <class N, class TIn, class TOut>
Degraded degraded_of(const std::string& params, const Input<TIn>& port,
                     const std::vector<Packet>& in, const Output<TOut>& out,
                     std::vector<Packet>* emitted = nullptr) {
  NodeHarness<N> h(params);
  EXPECT_TRUE(h.open());
  for (const Packet& p : in) h.push(port, p);
  EXPECT_TRUE(h.run());
  if (emitted) *emitted = h.outputs(out);
  EXPECT_TRUE(h.close());
  return h.degraded();
}

TEST(VoNodesDegraded, UntexturedAndEmptyFramesAreReportedWithTheirReason) {
  std::vector<Packet> frames;
  for (int i = 0; i < 5; ++i) {
    frames.push_back(Packet::make((i + 1) * kFrameNs,
                                  frame(cv::Mat(kH, kW, CV_8UC1, cv::Scalar(i == 2 ? 0 : 128)))));
  }
  frames.push_back(Packet::make(6 * kFrameNs, frame(cv::Mat())));
  // The first frame starts the sequence (nothing to track from): never reported.
  std::vector<Packet> klt_flow, phase_flow, ground, phase_ground;
  EXPECT_EQ(degraded_of<KltNode>("", KltNode::kImage, frames, KltNode::kFlow, &klt_flow),
            (Degraded{{"no_tracks", 4}, {"empty_frame", 1}}));
  EXPECT_EQ(degraded_of<PhaseCorrelationNode>("", PhaseCorrelationNode::kImage, frames,
                                              PhaseCorrelationNode::kFlow, &phase_flow),
            (Degraded{{"no_texture", 4}, {"empty_frame", 1}}));
  // The projection passes an empty field on without blaming itself.
  EXPECT_TRUE(degraded_of<GroundProjectionNode>(projection_params(), GroundProjectionNode::kFlowIn,
                                                klt_flow, GroundProjectionNode::kFlowOut, &ground)
                  .empty());
  degraded_of<GroundProjectionNode>(projection_params(), GroundProjectionNode::kFlowIn, phase_flow,
                                    GroundProjectionNode::kFlowOut, &phase_ground);
  // Every motion node: 6 fields, the first is the start, 5 without motion.
  EXPECT_EQ(degraded_of<IcrNode>("", IcrNode::kFlow, ground, IcrNode::kDisplacement),
            (Degraded{{"no_tracks", 5}}));
  EXPECT_EQ(degraded_of<RigidMotionNode>("", RigidMotionNode::kFlow, ground,
                                         RigidMotionNode::kDisplacement),
            (Degraded{{"no_tracks", 5}}));
  EXPECT_EQ(degraded_of<ArcMotionNode>("", ArcMotionNode::kFlow, phase_ground,
                                       ArcMotionNode::kDisplacement),
            (Degraded{{"no_tracks", 5}}));
}

TEST(VoNodesDegraded, ATexturedRunReportsNothing) {
  const Ground g = make_ground();
  const std::vector<Packet> frames = frames_for(g, arc_path(8, 0.012, 0.006));
  std::vector<Packet> flow, ground;
  EXPECT_TRUE(degraded_of<KltNode>("", KltNode::kImage, frames, KltNode::kFlow, &flow).empty());
  EXPECT_TRUE(degraded_of<GroundProjectionNode>(projection_params(), GroundProjectionNode::kFlowIn,
                                                flow, GroundProjectionNode::kFlowOut, &ground)
                  .empty());
  EXPECT_TRUE(degraded_of<IcrNode>("", IcrNode::kFlow, ground, IcrNode::kDisplacement).empty());
  EXPECT_TRUE(degraded_of<RigidMotionNode>("", RigidMotionNode::kFlow, ground,
                                           RigidMotionNode::kDisplacement)
                  .empty());
  EXPECT_TRUE(degraded_of<PhaseCorrelationNode>("", PhaseCorrelationNode::kImage, frames,
                                                PhaseCorrelationNode::kFlow)
                  .empty());
}

// A ground field with `n` tracks of a 1 cm forward step.
Packet ground_field(Timestamp t, int n) {
  msg::GroundFlow f;
  f.camera = "down";
  f.dt = 1.0 / 30.0;
  f.confidence = n > 0 ? 1.0 : 0.0;
  for (int i = 0; i < n; ++i) {
    msg::Track k;
    k.cur = cv::Point2f(0.7f + 0.01f * static_cast<float>(i % 5), 0.05f * static_cast<float>(i) - 0.1f);
    k.prev = k.cur + cv::Point2f(0.01f, 0.0f);
    k.quality = 1.0f;
    k.id = i;
    f.tracks.push_back(k);
  }
  return Packet::make(t, f);
}

TEST(VoNodesDegraded, FewTracksAreTooFewTracks) {
  const std::vector<Packet> in = {ground_field(kFrameNs, 20), ground_field(2 * kFrameNs, 3),
                                  ground_field(3 * kFrameNs, 0), ground_field(4 * kFrameNs, 20)};
  EXPECT_EQ(degraded_of<IcrNode>("", IcrNode::kFlow, in, IcrNode::kDisplacement),
            (Degraded{{"too_few_tracks", 1}, {"no_tracks", 1}}));
  EXPECT_EQ(degraded_of<RigidMotionNode>("", RigidMotionNode::kFlow, in,
                                         RigidMotionNode::kDisplacement),
            (Degraded{{"too_few_tracks", 1}, {"no_tracks", 1}}));
}

TEST(VoNodesDegraded, AProjectionThatDropsEveryTrackSaysSo) {
  msg::FlowField f;
  f.camera = "down";
  f.image_size = cv::Size(kW, kH);
  f.confidence = 1.0;
  msg::Track k;
  k.prev = cv::Point2f(100, 100);
  k.cur = cv::Point2f(101, 100);
  k.quality = 0.1f;
  f.tracks = {k, k};
  std::vector<Packet> out;
  EXPECT_EQ(degraded_of<GroundProjectionNode>(
                "{model: pinhole, calibration: \"" + calibration_file() +
                    "\", height: 0.6, min_quality: 0.5}",
                GroundProjectionNode::kFlowIn, {Packet::make(kFrameNs, f)},
                GroundProjectionNode::kFlowOut, &out),
            (Degraded{{"all_tracks_dropped", 1}}));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(out[0].get<msg::GroundFlow>().tracks.empty());
}

TEST(VoNodesDegraded, CameraFusionWithNeitherCameraUsable) {
  NodeHarness<CameraFusionNode> h;
  ASSERT_TRUE(h.open());
  const msg::GroundDisplacement none{"down", 0, 0, 0, 0, 0, 0, 0.0};
  const msg::GroundDisplacement good{"front", 0.01, 0, 0, 1e-6, 1e-6, 1e-6, 1.0};
  for (Timestamp t : {100, 200}) {  // 100: the first frame of both, not reported
    h.push(CameraFusionNode::kA, t, none);
    h.push(CameraFusionNode::kB, t, none);
  }
  h.push(CameraFusionNode::kA, 300, none);
  h.push(CameraFusionNode::kB, 300, good);
  ASSERT_TRUE(h.run());
  EXPECT_EQ(h.degraded(), (Degraded{{"no_usable_input", 1}}));
  EXPECT_EQ(h.counters().at("one_camera_only"), 1);
}

template <class N>
void check_out_of_order(const Input<msg::ImageFrame>& in, const Output<msg::FlowField>& out) {
  const Ground g = make_ground();
  NodeHarness<N> h;
  ASSERT_TRUE(h.open());
  const Timestamp stamps[] = {10, 20, 20, 15, 30};
  // One run() per frame: the harness orders what is pushed before a run() by stamp, as the
  // runtime does, so late frames only happen across calls.
  for (int i = 0; i < 5; ++i) {
    h.push(in, Packet::make(stamps[i] * kFrameNs, frame(render(g, 0.01 * i, 0, 0))));
    ASSERT_TRUE(h.run());
  }
  const auto flows = h.outputs(out);
  ASSERT_EQ(flows.size(), 3u);
  EXPECT_EQ(flows[2].stamp(), 30 * kFrameNs);
  EXPECT_NEAR(flows[2].template get<msg::FlowField>().dt, 10 * kFrameNs * 1e-9, 1e-9);
  EXPECT_EQ(h.counters().at("out_of_order"), 2);
  EXPECT_GE(h.warnings().size(), 2u);
}

TEST(VoNodes, OutOfOrderFramesAreRejectedAndCounted) {
  check_out_of_order<KltNode>(KltNode::kImage, KltNode::kFlow);
  check_out_of_order<PhaseCorrelationNode>(PhaseCorrelationNode::kImage, PhaseCorrelationNode::kFlow);
}

template <class N>
void check_size_change(const Input<msg::ImageFrame>& in, const Output<msg::FlowField>& out) {
  const Ground g = make_ground();
  NodeHarness<N> h;
  ASSERT_TRUE(h.open());
  const cv::Size sizes[] = {{kW, kH}, {kW, kH}, {160, 120}, {160, 120}, {160, 120}};
  for (int i = 0; i < 5; ++i) {
    h.push(in, Packet::make((i + 1) * kFrameNs, frame(render(g, 0.01 * i, 0, 0, sizes[i]))));
  }
  ASSERT_TRUE(h.run());
  const auto flows = h.outputs(out);
  ASSERT_EQ(flows.size(), 5u);
  EXPECT_FALSE(flows[1].template get<msg::FlowField>().tracks.empty());
  EXPECT_TRUE(flows[2].template get<msg::FlowField>().tracks.empty());  // restarted
  EXPECT_EQ(flows[2].template get<msg::FlowField>().confidence, 0.0);
  EXPECT_EQ(flows[2].template get<msg::FlowField>().image_size, cv::Size(160, 120));
  EXPECT_FALSE(flows[3].template get<msg::FlowField>().tracks.empty());
  EXPECT_EQ(h.counters().at("size_changes"), 1);
  ASSERT_FALSE(h.warnings().empty());
  EXPECT_NE(h.warnings()[0].find("320x240 to 160x120"), std::string::npos) << h.warnings()[0];
}

TEST(VoNodes, FrameSizeChangeResetsWithWarning) {
  check_size_change<KltNode>(KltNode::kImage, KltNode::kFlow);
  check_size_change<PhaseCorrelationNode>(PhaseCorrelationNode::kImage, PhaseCorrelationNode::kFlow);
}

TEST(VoNodes, SizeChangeMidStreamKeepsMetresRight) {
  // The projection follows the image size: after a switch to 160x120 (f halves) the chain still
  // measures the same motion in metres.
  const Ground g = make_ground();
  std::vector<Packet> frames;
  for (int i = 0; i < 8; ++i) {
    const cv::Size s = i < 4 ? cv::Size(kW, kH) : cv::Size(160, 120);
    frames.push_back(Packet::make((i + 1) * kFrameNs, frame(render(g, 0.012 * i, 0, 0, s))));
  }
  const std::vector<Packet> d = displacements("icr", frames);
  ASSERT_EQ(d.size(), 8u);
  EXPECT_EQ(d[4].get<msg::GroundDisplacement>().confidence, 0.0);
  for (int i : {1, 2, 3, 5, 6, 7}) {
    EXPECT_NEAR(d[i].get<msg::GroundDisplacement>().dx, 0.012, 5e-4) << i;
  }
}

TEST(VoNodes, GroundProjectionScalesCalibrationToImageSize) {
  // A 640x480 calibration used on 320x240 frames: focal length and principal point halve.
  const auto file = std::filesystem::temp_directory_path() / "furrow_vo_node_calib.yaml";
  {
    cv::FileStorage fs(file.string(), cv::FileStorage::WRITE);
    fs << "image_width" << 640 << "image_height" << 480;
    fs << "camera_matrix" << cv::Mat(cv::Matx33d(600, 0, 319.5, 0, 600, 239.5, 0, 0, 1));
    fs << "distortion_coefficients" << cv::Mat::zeros(1, 5, CV_64F);
  }
  NodeHarness<GroundProjectionNode> h("{model: pinhole, calibration: \"" + file.string() +
                                      "\", height: 0.6, ahead: 0.75}");
  ASSERT_TRUE(h.open());
  msg::FlowField f;
  f.camera = "down";
  f.image_size = cv::Size(kW, kH);
  f.confidence = 1.0;
  msg::Track t;
  t.prev = cv::Point2f(159.5f, 119.5f - 10.f);  // 10 px above the centre: 2 cm further ahead
  t.cur = cv::Point2f(159.5f + 5.f, 119.5f);
  t.quality = 1.f;
  f.tracks.push_back(t);
  h.push(GroundProjectionNode::kFlowIn, 5, f);
  ASSERT_TRUE(h.run());
  const auto g = h.values(GroundProjectionNode::kFlowOut);
  ASSERT_EQ(g.size(), 1u);
  ASSERT_EQ(g[0].tracks.size(), 1u);
  EXPECT_NEAR(g[0].tracks[0].prev.x, 0.77, 1e-6);
  EXPECT_NEAR(g[0].tracks[0].prev.y, 0.0, 1e-6);
  EXPECT_NEAR(g[0].tracks[0].cur.x, 0.75, 1e-6);
  EXPECT_NEAR(g[0].tracks[0].cur.y, -0.01, 1e-6);  // 5 px right = 1 cm to the vehicle's right
  std::filesystem::remove(file);
}

TEST(VoNodes, GroundProjectionReportsBadCalibration) {
  NodeHarness<GroundProjectionNode> h("{calibration: /nonexistent/down.yaml}");
  const Status s = h.open();
  ASSERT_FALSE(s);
  EXPECT_NE(s.message().find("/nonexistent/down.yaml"), std::string::npos) << s.message();
  NodeHarness<GroundProjectionNode> h2("{model: pinhole}");
  EXPECT_FALSE(h2.open());
}

TEST(VoNodes, CameraFusionWeighsByInverseVariance) {
  NodeHarness<CameraFusionNode> h;
  ASSERT_TRUE(h.open());
  msg::GroundDisplacement a{"down", 0.010, 0.001, 0.002, 1e-6, 1e-6, 1e-6, 1.0};
  msg::GroundDisplacement b{"front", 0.014, 0.003, 0.004, 3e-6, 1e-6, 4e-6, 0.5};
  h.push(CameraFusionNode::kA, 100, a);
  h.push(CameraFusionNode::kB, 100, b);
  msg::GroundDisplacement zero{"front", 0, 0, 0, 0, 0, 0, 0.0};  // no information
  h.push(CameraFusionNode::kA, 200, a);
  h.push(CameraFusionNode::kB, 200, zero);
  ASSERT_TRUE(h.run());
  const auto out = h.values(CameraFusionNode::kDisplacement);
  ASSERT_EQ(out.size(), 2u);
  // eq. 4.10: q = q1 + s1^2 / (s1^2 + s2^2) (q2 - q1)
  EXPECT_NEAR(out[0].dx, 0.010 + 0.25 * 0.004, 1e-12);
  EXPECT_NEAR(out[0].var_dx, 0.75e-6, 1e-15);
  EXPECT_NEAR(out[0].dy, 0.002, 1e-12);
  EXPECT_NEAR(out[0].dtheta, 0.002 + 0.2 * 0.002, 1e-12);
  EXPECT_EQ(out[0].camera, "down+front");
  EXPECT_NEAR(out[1].dx, 0.010, 1e-15);  // the zero-confidence camera is ignored
  EXPECT_EQ(out[1].confidence, 1.0);
}

TEST(VoNodes, OdometryRejectsOutOfOrderAndNaN) {
  NodeHarness<OdometryNode> h("{model: thesis}");
  ASSERT_TRUE(h.open());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  msg::GroundDisplacement step{"down", 0.01, 0.0, 0.0, 1e-8, 1e-8, 1e-8, 1.0};
  msg::GroundDisplacement bad{"down", nan, 0.0, 0.0, 1e-8, 1e-8, 1e-8, 1.0};
  h.push(OdometryNode::kDisplacement, 10, step);
  h.push(OdometryNode::kDisplacement, 20, step);
  h.push(OdometryNode::kDisplacement, 30, bad);
  ASSERT_TRUE(h.run());
  h.push(OdometryNode::kDisplacement, 25, step);  // stamp before the last one
  h.push(OdometryNode::kDisplacement, 40, step);
  ASSERT_TRUE(h.run());
  const auto poses = h.values(OdometryNode::kPose);
  const auto inc = h.values(OdometryNode::kIncrement);
  ASSERT_EQ(poses.size(), 4u);
  ASSERT_EQ(inc.size(), 4u);
  for (const auto& p : poses) expect_finite(p);
  EXPECT_NEAR(poses.back().x, 0.03, 1e-12);
  EXPECT_EQ(h.counters().at("out_of_order"), 1);
  EXPECT_EQ(h.counters().at("non_finite"), 1);
  EXPECT_NEAR(inc[1].d_distance, 0.01, 1e-12);
  EXPECT_NEAR(inc[1].dt, 10e-9, 1e-15);
  EXPECT_EQ(inc[2].confidence, 0.0);
  EXPECT_GT(inc[3].covariance(0, 0), 0.0);
}

TEST(VoNodes, OdometryModelsAgreeOnAnArc) {
  // Constant curvature: exact_arc and se2 land on the circle; thesis (eq. 4.6) lags slightly.
  const double ds = 0.01, dth = 0.01;
  const double chord = 2 * ds / dth * std::sin(dth / 2);
  msg::GroundDisplacement step{"down", chord * std::cos(dth / 2), chord * std::sin(dth / 2), dth,
                               1e-8, 1e-8, 1e-8, 1.0};
  std::vector<Packet> in;
  for (int i = 0; i < 100; ++i) in.push_back(Packet::make((i + 1) * kFrameNs, step));
  const Pose truth = arc_path(101, ds, dth).back();
  for (const char* model : {"se2", "exact_arc"}) {
    const auto p = run_node<OdometryNode>(std::string("{model: ") + model + "}",
                                          OdometryNode::kDisplacement, in, OdometryNode::kPose);
    const auto& last = p.back().get<msg::Pose2D>();
    EXPECT_NEAR(last.x, truth.x, 1e-9) << model;
    EXPECT_NEAR(last.y, truth.y, 1e-9) << model;
    EXPECT_NEAR(last.theta, truth.theta, 1e-12) << model;
  }
}

TEST(VoNodes, IntentionFilterDropsImprobableRotation) {
  // A 0.01 rad rotation while the controller says "straight" is vibration: dropped.
  msg::GroundFlow f;
  f.camera = "down";
  f.confidence = 1.0;
  msg::Track t;
  t.cur = cv::Point2f(0.75f, 0.f);
  // Camera moved 1 cm forward and 7.5 mm left: the arc model says ~0.01 rad.
  t.prev = cv::Point2f(0.76f, 0.0075f);
  f.tracks.push_back(t);
  msg::ActuatorCommand straight;
  straight.main_clutch = 1.0;
  straight.brake = 0.0;
  for (bool filter : {false, true}) {
    NodeHarness<ArcMotionNode> h(filter ? "{intention_filter: true}" : "");
    ASSERT_TRUE(h.open());
    h.push(ArcMotionNode::kActuators, 5, straight);
    h.push(ArcMotionNode::kFlow, 10, f);
    ASSERT_TRUE(h.run());
    const auto d = h.values(ArcMotionNode::kDisplacement);
    ASSERT_EQ(d.size(), 1u);
    if (filter) {
      EXPECT_EQ(d[0].dtheta, 0.0);
      EXPECT_NEAR(d[0].dx, 0.01, 1e-6);
      EXPECT_EQ(h.counters().at("heading_rejected"), 1);
    } else {
      EXPECT_NEAR(d[0].dtheta, 0.0075 / 0.755, 2e-4);
    }
  }
  msg::ActuatorCommand left = straight;
  left.left_clutch = 0.0;
  EXPECT_EQ(ArcMotionNode::intention_of(left), DrivingIntention::kTurnLeft);
  EXPECT_EQ(ArcMotionNode::intention_of(msg::ActuatorCommand::safe()), DrivingIntention::kStopped);
}

TEST(VoNodes, ArcMotionNeedsCameraAheadOfAxle) {
  msg::GroundFlow f;
  f.camera = "down";
  f.confidence = 1.0;
  msg::Track t;
  t.prev = cv::Point2f(0.01f, 0.f);
  t.cur = cv::Point2f(0.0f, 0.f);
  f.tracks.push_back(t);
  NodeHarness<ArcMotionNode> h;
  ASSERT_TRUE(h.open());
  h.push(ArcMotionNode::kFlow, 10, f);
  const Status s = h.run();
  ASSERT_FALSE(s);
  EXPECT_NE(s.message().find("ahead"), std::string::npos);
}

}  // namespace
}  // namespace furrow::vo
