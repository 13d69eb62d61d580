// SPDX-License-Identifier: Apache-2.0
#include "io/capture_dataset.hpp"

#include <algorithm>
#include <thread>

#include "furrow/clock.hpp"
#include "furrow/plugin.hpp"

namespace fs = std::filesystem;

namespace furrow::io {

void CaptureDataset::declare(Contract<Params>& c) {
  c.summary("Replays a dataset folder (images, ground truth, servo, actuators) merged by stamp")
      .source()
      .thesis("4.3, 5.2, 7.1")
      .description(
          "Streams are read lazily (CSV lines in order, images decoded `prefetch` frames ahead on "
          "a thread per image stream, never the whole dataset) "
          "and emitted in recorded-stamp order. Replay mode runs as fast as the graph consumes; "
          "live mode paces at the recorded stamps scaled by --realtime. A port whose stream the "
          "dataset lacks never emits.")
      .example(
          "- id: data\n  type: capture.dataset\n  params: {path: \"${dataset}\", require: [down, "
          "groundtruth]}");
  c.output(kDown)
      .output(kFront)
      .output(kStereo)
      .output(kGroundtruth)
      .output(kServo)
      .output(kActuators);
  c.param(&Params::path, "path", "dataset folder (holds dataset.yaml)").required();
  c.param(&Params::require, "require",
          "streams that must be present (down, front, stereo, groundtruth, servo, actuators); "
          "a missing one fails at open()");
  c.param(&Params::streams, "streams", "streams to replay; empty = every stream present");
  c.param(&Params::restamp, "restamp",
          "live mode: none keeps the recorded stamps; monotonic stamps every packet with "
          "CLOCK_MONOTONIC when it is emitted, as capture.camera does, so a recording rehearses "
          "an onboard graph (latency measured from the stamp, e.g. actuation.sink stamp_clock)")
      .choices({"none", "monotonic"});
  c.param(&Params::skip_corrupt, "skip_corrupt",
          "count and skip missing or undecodable images instead of failing");
  c.param(&Params::prefetch, "prefetch",
          "images decoded ahead per image stream, each stream on its own thread, while the graph "
          "works on the current ones (memory: this many frames per stream); 0 = decode in the "
          "source's own call, one image at a time")
      .range(0, 64);
}

namespace {
bool known_stream(const std::string& s) {
  const auto& n = all_stream_names();
  return std::find(n.begin(), n.end(), s) != n.end();
}
std::string known_list() {
  std::string r;
  for (const auto& n : all_stream_names()) r += (r.empty() ? "" : ", ") + n;
  return r;
}
}  // namespace

std::optional<std::int64_t> CaptureDataset::Source::peek() {
  if (image) return image->peek_stamp();
  return record->peek_stamp();
}

Status CaptureDataset::open(Context& ctx) {
  ctx_ = &ctx;
  const fs::path dir = ctx.resolve_path(p_.path);
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    return Status::error("dataset folder '" + p_.path + "' does not exist");
  for (const auto& s : p_.require) {
    if (!known_stream(s))
      return Status::error("require: unknown stream '" + s + "' (known: " + known_list() + ")");
  }
  for (const auto& s : p_.streams) {
    if (!known_stream(s))
      return Status::error("streams: unknown stream '" + s + "' (known: " + known_list() + ")");
  }
  auto wanted = [&](const std::string& s) {
    return p_.streams.empty() ||
           std::find(p_.streams.begin(), p_.streams.end(), s) != p_.streams.end();
  };
  auto present = [&](const std::string& s) {
    if (s == io::kStereo) return fs::exists(dir / "stereo" / "left" / "timestamps.csv", ec);
    if (s == io::kGroundtruth) return fs::exists(dir / "groundtruth.tum", ec);
    if (s == io::kServo) return fs::exists(dir / "servo.csv", ec);
    if (s == io::kActuators) return fs::exists(dir / "actuators.csv", ec);
    return fs::exists(dir / s / "timestamps.csv", ec);
  };
  for (const auto& s : p_.require) {
    if (!present(s)) {
      return Status::error("dataset '" + dir.string() + "' has no required stream '" + s + "'");
    }
  }
  sources_.clear();
  ImageStreamReader::Options opt;
  opt.skip_corrupt = p_.skip_corrupt;
  opt.prefetch = p_.prefetch;
  for (const auto& name : all_stream_names()) {
    if (!wanted(name) || !present(name)) continue;
    Source src;
    src.name = name;
    Status st;
    if (name == io::kDown || name == io::kFront) {
      src.image.emplace();
      st = src.image->open(dir, name, opt);
    } else if (name == io::kStereo) {
      src.image.emplace();
      src.right.emplace();
      st = src.image->open(dir, "stereo/left", opt);
      if (st) st = src.right->open(dir, "stereo/right", opt);
    } else {
      src.record.emplace();
      const auto kind = name == io::kGroundtruth ? RecordStreamReader::Kind::kGroundtruth
                        : name == io::kServo     ? RecordStreamReader::Kind::kServo
                                                 : RecordStreamReader::Kind::kActuators;
      const char* file = name == io::kGroundtruth ? "groundtruth.tum"
                         : name == io::kServo     ? "servo.csv"
                                                  : "actuators.csv";
      st = src.record->open(dir / file, kind);
    }
    if (!st) return st;
    sources_.push_back(std::move(src));
  }
  if (sources_.empty())
    ctx.warning("dataset '" + dir.string() + "' has none of the selected streams");
  first_stamp_.reset();
  emitted_ = 0;
  restamp_monotonic_ = p_.restamp == "monotonic" && ctx.mode() == RunMode::kLive;
  if (p_.restamp == "monotonic" && !restamp_monotonic_) {
    ctx.warning("restamp: monotonic applies in live mode only; replay keeps the recorded stamps");
  }
  return Status::ok();
}

Status CaptureDataset::emit_one(Source& s, OutputSet& out) {
  std::int64_t stamp = 0, index = 0;
  if (s.name == io::kDown || s.name == io::kFront) {
    msg::ImageFrame f;
    f.camera = s.name;
    Status st = s.image->next(stamp, index, f.image);
    if (!st) return st.is_end_of_stream() ? Status::ok() : st;
    f.index = index;
    out.emit(s.name == io::kDown ? kDown : kFront, restamp_.value_or(stamp), std::move(f));
  } else if (s.name == io::kStereo) {
    msg::ImagePair pair;
    std::int64_t rstamp = 0, rindex = 0;
    Status st = s.image->next(stamp, index, pair.left.image);
    if (!st) return st.is_end_of_stream() ? Status::ok() : st;
    st = s.right->next(rstamp, rindex, pair.right.image);
    // With skip_corrupt, one side may have lost a frame: drop frames until the stamps agree.
    while (st.is_ok() && rstamp != stamp && p_.skip_corrupt) {
      ctx_->count("unpaired_stereo_frames");
      if (rstamp < stamp) {
        st = s.right->next(rstamp, rindex, pair.right.image);
      } else {
        st = s.image->next(stamp, index, pair.left.image);
      }
    }
    if (st.is_end_of_stream()) return Status::ok();
    if (!st) return st;
    if (rstamp != stamp) {
      return Status::error("stereo frame " + std::to_string(index) + ": left stamp " +
                           std::to_string(stamp) + " ns differs from right stamp " +
                           std::to_string(rstamp) +
                           " ns (stereo/left/timestamps.csv vs stereo/right/timestamps.csv)");
    }
    pair.left.camera = "stereo/left";
    pair.right.camera = "stereo/right";
    pair.left.index = index;
    pair.right.index = rindex;
    out.emit(kStereo, restamp_.value_or(stamp), std::move(pair));
  } else if (s.name == io::kGroundtruth) {
    msg::Pose2D pose;
    Status st = s.record->next(stamp, &pose, nullptr, nullptr);
    if (!st) return st.is_end_of_stream() ? Status::ok() : st;
    out.emit(kGroundtruth, restamp_.value_or(stamp), pose);
  } else if (s.name == io::kServo) {
    msg::ServoCommand servo;
    Status st = s.record->next(stamp, nullptr, &servo, nullptr);
    if (!st) return st.is_end_of_stream() ? Status::ok() : st;
    out.emit(kServo, restamp_.value_or(stamp), servo);
  } else {
    msg::ActuatorCommand cmd;
    Status st = s.record->next(stamp, nullptr, nullptr, &cmd);
    if (!st) return st.is_end_of_stream() ? Status::ok() : st;
    out.emit(kActuators, restamp_.value_or(stamp), cmd);
  }
  return Status::ok();
}

Status CaptureDataset::produce(OutputSet& out) {
  if (ctx_->stop_requested()) return Status::end_of_stream();
  std::optional<std::int64_t> next;
  for (auto& s : sources_) {
    const auto t = s.peek();
    if (t && (!next || *t < *next)) next = t;
  }
  if (!next) return Status::end_of_stream();
  if (ctx_->mode() == RunMode::kLive && ctx_->realtime_factor() > 0) {
    if (!first_stamp_) {
      first_stamp_ = *next;
      wall0_ = std::chrono::steady_clock::now();
    }
    const double dt = to_seconds(*next - *first_stamp_) / ctx_->realtime_factor();
    std::this_thread::sleep_until(wall0_ +
                                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                      std::chrono::duration<double>(dt)));
  }
  restamp_.reset();
  if (restamp_monotonic_) {
    // One stamp for everything recorded at this instant: streams that were in sync stay in sync.
    restamp_ = monotonic_ns();
  }
  for (auto& s : sources_) {
    const auto t = s.peek();
    if (!t || *t != *next) continue;
    Status st = emit_one(s, out);
    if (!st) return st;
  }
  for (auto& s : sources_) {
    // Surface skipped frames as counters once per change.
    if (!s.image) continue;
    const std::int64_t skipped = s.image->skipped() + (s.right ? s.right->skipped() : 0);
    if (skipped > s.reported_skipped) {
      ctx_->count("skipped_frames", skipped - s.reported_skipped);
      ctx_->warning("skipped " + std::to_string(skipped - s.reported_skipped) +
                    " missing or corrupt image(s) in stream '" + s.name + "'");
      s.reported_skipped = skipped;
    }
  }
  ++emitted_;
  return Status::ok();
}

Status CaptureDataset::close(Context&) {
  sources_.clear();
  return Status::ok();
}

}  // namespace furrow::io

FURROW_REGISTER_NODE(furrow::io::CaptureDataset, "capture.dataset")
