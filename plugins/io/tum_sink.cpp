// SPDX-License-Identifier: Apache-2.0
#include "io/tum_sink.hpp"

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

Status TumSink::open(Context& ctx) {
  if (Status st = file_.open(ctx, p_.path); !st) return st;
  if (p_.header) file_.write_line("# t x y z qx qy qz qw");
  return Status::ok();
}

Status TumSink::process(const InputSet& in, OutputSet&) {
  const msg::Pose2D* p = in.get(kPose);
  if (!p) return Status::ok();
  file_.write_line(format_tum_line(in.stamp(), p->x, p->y, p->theta));
  return file_.status();
}

Status TumSink::close(Context&) { return file_.close(); }

}  // namespace furrow::io

FURROW_REGISTER_NODE(furrow::io::TumSink, "io.tum_sink")
