#include "io/tum_sink.hpp"

#include <filesystem>

#include "furrow/plugin.hpp"
#include "io/dataset.hpp"

namespace furrow::io {

void TumSink::declare(Contract<Params>& c) {
  c.summary("Writes poses as a TUM trajectory (t x y z qx qy qz qw)")
      .example(
          "- id: traj\n  type: io.tum_sink\n  params: {path: \"${out}/trajectory.tum\"}\n  inputs: "
          "{pose: ekf.pose}");
  c.input(kPose);
  c.param(&Params::path, "path", "output file; folders are created").required();
  c.param(&Params::header, "header", "write a '# t x y z qx qy qz qw' comment line first");
}

Status TumSink::open(Context&) {
  const std::filesystem::path path(p_.path);
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  file_.open(path);
  if (!file_) return Status::error("cannot write '" + p_.path + "'");
  if (p_.header) file_ << "# t x y z qx qy qz qw\n";
  lines_ = 0;
  return Status::ok();
}

Status TumSink::process(const InputSet& in, OutputSet&) {
  const msg::Pose2D* p = in.get(kPose);
  if (!p) return Status::ok();
  file_ << format_tum_line(in.stamp(), p->x, p->y, p->theta) << "\n";
  ++lines_;
  if (!file_)
    return Status::error("write to '" + p_.path + "' failed at line " + std::to_string(lines_));
  return Status::ok();
}

Status TumSink::close(Context&) {
  if (!file_.is_open()) return Status::ok();
  file_.flush();
  const bool ok = static_cast<bool>(file_);
  file_.close();
  return ok ? Status::ok() : Status::error("flushing '" + p_.path + "' failed");
}

}  // namespace furrow::io

FURROW_REGISTER_NODE(furrow::io::TumSink, "io.tum_sink")
