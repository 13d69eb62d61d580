// SPDX-License-Identifier: Apache-2.0
#include "io/record.hpp"

#include <tuple>

#include "furrow/output_file.hpp"
#include "furrow/plugin.hpp"

namespace furrow::io {

void Record::declare(Contract<Params>& c) {
  c.summary(
       "Records any connected streams to a dataset folder (PNG + CSV, renamed into place at close)")
      .description(
          "Writes <path>.partial and renames it to <path> at close, dataset.yaml last, so a crash "
          "never leaves a half dataset under the final name. A failed run keeps <path>.partial "
          "(whole CSV lines and images up to a fraction of a second before the end) and leaves an "
          "earlier <path> alone. Unconnected inputs are not written.")
      .example(
          "- id: rec\n  type: io.record\n  params: {path: \"${out}/recording\"}\n  inputs: {down: "
          "data.down, groundtruth: data.groundtruth}");
  c.input(kDown).input(kFront).input(kStereo).input(kGroundtruth).input(kServo).input(kActuators);
  c.param(&Params::path, "path", "dataset folder to create").required();
  c.param(&Params::overwrite, "overwrite",
          "replace an existing folder at close (else open() fails)");
  c.param(&Params::calibration_dir, "calibration_dir",
          "folder whose *.yaml calibration files are copied into calib/ (e.g. ${dataset}/calib)");
  c.param(&Params::name, "name", "dataset name written to dataset.yaml (default: folder name)");
  c.param(&Params::info_from, "info_from",
          "dataset folder whose dataset.yaml camera mountings and station pose are copied (e.g. "
          "${dataset} when re-recording a replay)");
  c.param(&Params::down_mount, "down_mount",
          "downward camera on the body: [x, y, z, pitch_down, yaw] (x forward, y left, z up, "
          "origin at the axle centre on the ground); empty: not recorded")
      .unit("m, m, m, rad, rad");
  c.param(&Params::front_mount, "front_mount", "forward camera on the body, as down_mount")
      .unit("m, m, m, rad, rad");
  c.param(&Params::station, "station",
          "stereo station: [x, y, theta, mount_height, baseline] (world pose of the pan axis); "
          "empty: not recorded")
      .unit("m, m, rad, m, m");
}

namespace {
Status mounting_from(const std::vector<double>& v, const char* param, CameraMounting& m) {
  if (v.size() != 5) {
    return Status::error(std::string(param) + ": expected [x, y, z, pitch_down, yaw] (5 numbers), got " +
                         std::to_string(v.size()));
  }
  m = CameraMounting{v[0], v[1], v[2], v[3], v[4]};
  return Status::ok();
}
}  // namespace

Status Record::open(Context& ctx) {
  failed_ = false;
  info_ = DatasetInfo{};
  if (!p_.info_from.empty()) {
    std::string error;
    const auto from = read_dataset_info(ctx.resolve_path(p_.info_from), &error);
    if (!from) return Status::error("info_from: " + error);
    info_.cameras = from->cameras;
    info_.station = from->station;
  }
  for (const auto& [v, param, stream] :
       {std::tuple{&p_.down_mount, "down_mount", io::kDown},
        std::tuple{&p_.front_mount, "front_mount", io::kFront}}) {
    if (v->empty()) continue;
    CameraMounting m;
    if (Status st = mounting_from(*v, param, m); !st) return st;
    info_.cameras[stream] = m;
  }
  if (!p_.station.empty()) {
    if (p_.station.size() != 5) {
      return Status::error("station: expected [x, y, theta, mount_height, baseline] (5 numbers), "
                           "got " + std::to_string(p_.station.size()));
    }
    if (!(p_.station[4] > 0.0)) {
      return Status::error("station: baseline must be > 0, got " + std::to_string(p_.station[4]));
    }
    info_.station = StationInfo{p_.station[0], p_.station[1], p_.station[2], p_.station[3],
                                p_.station[4]};
  }
  Status st = writer_.open(p_.path, p_.overwrite);
  if (!st) return st;
  if (!p_.calibration_dir.empty()) {
    st = writer_.copy_calibration(p_.calibration_dir);
    if (!st) {
      writer_.abort();
      return st;
    }
  }
  return Status::ok();
}

Status Record::process(const InputSet& in, OutputSet&) {
  const Timestamp t = in.stamp();
  Status st;
  if (const auto* f = in.get(kDown)) st = writer_.write_image(io::kDown, t, f->image);
  if (st)
    if (const auto* f = in.get(kFront)) st = writer_.write_image(io::kFront, t, f->image);
  if (st)
    if (const auto* p = in.get(kStereo))
      st = writer_.write_stereo(t, p->left.image, p->right.image);
  if (st)
    if (const auto* p = in.get(kGroundtruth)) st = writer_.write_groundtruth(t, *p);
  if (st)
    if (const auto* s = in.get(kServo)) st = writer_.write_servo(t, *s);
  if (st)
    if (const auto* a = in.get(kActuators)) st = writer_.write_actuators(t, *a);
  if (!st) failed_ = true;
  return st;
}

Status Record::close(Context& ctx) {
  if (!writer_.is_open()) return Status::ok();
  DatasetInfo info = info_;
  info.name = p_.name.empty() ? std::filesystem::path(p_.path).filename().string() : p_.name;
  info.generator = "io.record";
  if (failed_ || run_failed(ctx)) {
    // What was recorded stays in <path>.partial, a complete dataset up to the failure (its
    // dataset.yaml written); an earlier <path> is not replaced by a failed run's recording.
    const Status st = writer_.keep_partial(std::move(info));
    ctx.info("the run failed: what was recorded is kept in '" + writer_.temp_dir().string() +
             "'; '" + p_.path + "' was left as it was");
    return st;
  }
  return writer_.finish(std::move(info));
}

}  // namespace furrow::io

FURROW_REGISTER_NODE(furrow::io::Record, "io.record")
