#include "io/record.hpp"

#include "furrow/plugin.hpp"

namespace furrow::io {

void Record::declare(Contract<Params>& c) {
  c.summary(
       "Records any connected streams to a dataset folder (PNG + CSV, renamed into place at close)")
      .description(
          "Writes <path>.partial and renames it to <path> at close, dataset.yaml last, so a crash "
          "never leaves a half dataset under the final name. Unconnected inputs are not written.")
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
}

Status Record::open(Context&) {
  failed_ = false;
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

Status Record::close(Context&) {
  if (!writer_.is_open()) return Status::ok();
  if (failed_) {
    writer_.abort();
    return Status::ok();
  }
  DatasetInfo info;
  info.name = p_.name.empty() ? std::filesystem::path(p_.path).filename().string() : p_.name;
  info.generator = "io.record";
  return writer_.finish(std::move(info));
}

}  // namespace furrow::io

FURROW_REGISTER_NODE(furrow::io::Record, "io.record")
