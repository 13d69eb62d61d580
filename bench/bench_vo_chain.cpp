// SPDX-License-Identifier: Apache-2.0
// Frames per second of the visual odometry chain at 320x240 on one thread (docs/vo.md):
//   vo.klt -> vo.ground_projection -> vo.icr (or vo.rigid_motion) -> vo.odometry
// The node objects are called directly (the same process() the runtime calls, without the TBB
// graph), with cv::setNumThreads(1). Frames: a downward camera 0.6 m above a real ground texture
// (../shared/data/textures/gravel.png, 2 mm per texel; procedural when absent) driving an arc of
// 12 mm and 0.004 rad per frame, 60 frames per pass. Counters: fps, and the final position error
// of the chain against the rendered path (a sanity check that the benchmark measures working
// code). Times and fps are CPU time of the one benchmark thread: on a shared machine the wall
// time is inflated by load.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "furrow/graph.hpp"
#include "furrow/messages.hpp"
#include "vo/ground_projection_node.hpp"
#include "vo/icr_node.hpp"
#include "vo/klt_node.hpp"
#include "vo/odometry_node.hpp"
#include "vo/phase_correlation_node.hpp"
#include "vo/arc_motion_node.hpp"
#include "vo/rigid_motion_node.hpp"

namespace {

using namespace furrow;

constexpr int kW = 320, kH = 240;
constexpr double kF = 300.0, kHeight = 0.6, kAhead = 0.75, kTexel = 0.002;
constexpr int kFrames = 60;
constexpr double kStep = 0.012, kTurn = 0.004;

struct Pose {
  double x, y, theta;
};

cv::Mat ground_texture() {
  std::filesystem::path dir = FURROW_SHARED_DATA_DIR;
  if (const char* env = std::getenv("FURROW_SHARED_DATA")) dir = env;
  cv::Mat tex = cv::imread((dir / "textures" / "gravel.png").string(), cv::IMREAD_GRAYSCALE);
  if (tex.empty()) {
    tex.create(512, 512, CV_8U);
    cv::RNG rng(1);
    rng.fill(tex, cv::RNG::UNIFORM, 0, 256);
    cv::GaussianBlur(tex, tex, cv::Size(7, 7), 1.5);
  }
  cv::resize(tex, tex, cv::Size(1024, 1024), 0, 0, cv::INTER_CUBIC);  // 2 mm texels over 2 m
  return tex;
}

cv::Mat render(const cv::Mat& tex, const Pose& p) {
  cv::Mat mx(kH, kW, CV_32F), my(kH, kW, CV_32F);
  const double c = std::cos(p.theta), s = std::sin(p.theta);
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) {
      const double bx = kAhead - (v - 0.5 * kH) * kHeight / kF;
      const double by = -(u - 0.5 * kW) * kHeight / kF;
      mx.at<float>(v, u) = static_cast<float>((p.x + c * bx - s * by - 0.1) / kTexel);
      my.at<float>(v, u) = static_cast<float>((p.y + s * bx + c * by + 0.5) / kTexel);
    }
  }
  cv::Mat out;
  cv::remap(tex, out, mx, my, cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
  return out;
}

struct Data {
  std::vector<msg::ImageFrame> frames;
  std::vector<Pose> path;
  std::string calib;
};

const Data& data() {
  static const Data d = [] {
    Data d;
    const cv::Mat tex = ground_texture();
    Pose p{0, 0, 0};
    for (int i = 0; i < kFrames; ++i) {
      d.path.push_back(p);
      d.frames.push_back(msg::ImageFrame{"down", i, render(tex, p)});
      const double mid = p.theta + 0.5 * kTurn;
      const double chord = 2.0 * kStep / kTurn * std::sin(0.5 * kTurn);
      p = {p.x + chord * std::cos(mid), p.y + chord * std::sin(mid), p.theta + kTurn};
    }
    d.calib = (std::filesystem::temp_directory_path() / "furrow_bench_vo_chain_down.yaml").string();
    cv::FileStorage fs(d.calib, cv::FileStorage::WRITE);
    fs << "image_width" << kW << "image_height" << kH;
    fs << "camera_matrix" << cv::Mat(cv::Matx33d(kF, 0, 0.5 * kW, 0, kF, 0.5 * kH, 0, 0, 1));
    fs << "distortion_coefficients" << cv::Mat::zeros(1, 5, CV_64F);
    return d;
  }();
  return d;
}

class BenchContext : public Context {
 public:
  const std::string& node_id() const override { return id_; }
  const std::string& node_type() const override { return id_; }
  RunMode mode() const override { return RunMode::kReplay; }
  double realtime_factor() const override { return 0.0; }
  bool stop_requested() const override { return false; }
  const std::filesystem::path& graph_dir() const override { return dir_; }
  void info(const std::string&) override {}
  void warning(const std::string&) override {}
  void count(const std::string&, std::int64_t) override {}

 private:
  std::string id_ = "bench";
  std::filesystem::path dir_ = ".";
};

// One node object with its contract, called the way the runtime calls it (single input port).
template <class N>
class Stage {
 public:
  explicit Stage(const std::string& yaml) : type_(make_node_type<N>("bench.node")) {
    params_ = make_params_from_yaml(type_, yaml, "bench");
    node_ = type_.create(params_.get());
    if (!node_->open(ctx_)) throw std::runtime_error("open failed");
  }
  // Runs process() on `p` (into the first input port of its type); returns the first packet
  // emitted.
  Packet operator()(const Packet& p) {
    slots_.assign(type_.contract.inputs.size(), Packet());
    for (std::size_t i = 0; i < slots_.size(); ++i) {
      if (type_.contract.inputs[i].type == p.type_name()) {
        slots_[i] = p;
        break;
      }
    }
    sink_.clear();
    InputSet in(type_.contract, slots_.data(), p.stamp());
    OutputSet out(type_.contract, sink_);
    if (!node_->process(in, out)) throw std::runtime_error("process failed");
    return sink_.empty() ? Packet() : sink_.front().packet;
  }

 private:
  NodeTypeInfo type_;
  std::shared_ptr<void> params_;
  std::unique_ptr<Node> node_;
  BenchContext ctx_;
  std::vector<Packet> slots_;
  std::vector<OutputSet::Emission> sink_;
};

template <class Front, class Motion>
void run_chain(benchmark::State& state, const std::string& front_params,
               const std::string& motion_params) {
  cv::setNumThreads(1);
  const Data& d = data();
  const std::string proj = "{model: pinhole, calibration: \"" + d.calib +
                           "\", height: 0.6, ahead: 0.75}";
  std::int64_t frames = 0;
  double final_error = 0.0, distance = 0.0;
  for (auto _ : state) {
    state.PauseTiming();  // a fresh chain per pass over the sequence (the path does not loop)
    Stage<Front> front(front_params);
    Stage<vo::GroundProjectionNode> project(proj);
    Stage<Motion> motion(motion_params);
    Stage<vo::OdometryNode> odom("{}");
    Packet pose;
    state.ResumeTiming();
    for (int i = 0; i < kFrames; ++i) {
      const Packet img = Packet::make<msg::ImageFrame>((i + 1) * 33'333'333LL, d.frames[i]);
      pose = odom(motion(project(front(img))));
      ++frames;
    }
    state.PauseTiming();
    const auto& p = pose.get<msg::Pose2D>();
    final_error = std::hypot(p.x - d.path.back().x, p.y - d.path.back().y);
    distance = kStep * (kFrames - 1);
    state.ResumeTiming();
  }
  state.counters["fps"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.counters["final_err_pct"] = 100.0 * final_error / distance;
}

void BM_KltIcrChain320(benchmark::State& s) {
  run_chain<vo::KltNode, vo::IcrNode>(s, "{}", "{}");
}
void BM_KltRigidChain320(benchmark::State& s) {
  run_chain<vo::KltNode, vo::RigidMotionNode>(s, "{}", "{}");
}
void BM_PhaseArcChain320(benchmark::State& s) {
  run_chain<vo::PhaseCorrelationNode, vo::ArcMotionNode>(s, "{subpixel: sinc}", "{}");
}

}  // namespace

BENCHMARK(BM_KltIcrChain320)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KltRigidChain320)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PhaseArcChain320)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
