// SPDX-License-Identifier: Apache-2.0
// util.csv_sink: writes every packet it receives as a CSV line `stamp_ns,type,values...`.
// Scalar: value. Pose2D: x,y,theta. RangeBearing: valid,range,bearing,cov_rr,cov_rb,cov_bb,
// world_x,world_y. MotionIncrement: d_distance,d_theta,confidence. GroundDisplacement:
// dx,dy,dtheta,confidence. ServoCommand: pan_angle,applied_pan_angle. ActuatorCommand:
// left_clutch,right_clutch,main_clutch,brake,throttle,gear. Other types: only their name.
// Written through furrow::OutputFile: whole lines on disk within a fraction of a second, the
// final name replaced only when the run ends well (docs/graph_yaml.md, "Output files").
#include <iomanip>
#include <sstream>

#include "furrow/msg/estimate.hpp"
#include "furrow/output_file.hpp"
#include "furrow/plugin.hpp"

namespace furrow::util {

class CsvSink : public Node {
 public:
  struct Params {
    std::string path;
    bool header = true;
  };
  static constexpr Input<AnyMessage> kIn{"in", "packets of any type"};
  static void declare(Contract<Params>& c) {
    c.summary("Writes packets to a CSV file (stamp, type, values)");
    c.input(kIn);
    c.param(&Params::path, "path", "output file; folders are created").required();
    c.param(&Params::header, "header", "write a header line");
  }
  explicit CsvSink(const Params& p) : p_(p) {}

  Status open(Context& ctx) override {
    if (Status st = file_.open(ctx, p_.path); !st) return st;
    line_ << std::setprecision(17);
    if (p_.header) file_.write_line("stamp_ns,type,value");
    return Status::ok();
  }
  Status process(const InputSet& in, OutputSet&) override {
    const Packet& p = *in.packet(kIn);
    line_.str(std::string());
    line_ << p.stamp() << "," << p.type_name();
    if (const auto* s = p.get_if<msg::Scalar>()) line_ << "," << s->value;
    if (const auto* q = p.get_if<msg::Pose2D>()) line_ << "," << q->x << "," << q->y << "," << q->theta;
    if (const auto* r = p.get_if<msg::RangeBearing>()) {
      line_ << "," << r->valid << "," << r->range << "," << r->bearing << "," << r->covariance(0, 0)
            << "," << r->covariance(0, 1) << "," << r->covariance(1, 1) << "," << r->world_x << ","
            << r->world_y;
    }
    if (const auto* m = p.get_if<msg::MotionIncrement>()) {
      line_ << "," << m->d_distance << "," << m->d_theta << "," << m->confidence;
    }
    if (const auto* g = p.get_if<msg::GroundDisplacement>()) {
      line_ << "," << g->dx << "," << g->dy << "," << g->dtheta << "," << g->confidence;
    }
    if (const auto* s = p.get_if<msg::ServoCommand>()) {
      line_ << "," << s->pan_angle << "," << s->applied_pan_angle;
    }
    if (const auto* a = p.get_if<msg::ActuatorCommand>()) {
      line_ << "," << a->left_clutch << "," << a->right_clutch << "," << a->main_clutch << ","
            << a->brake << "," << a->throttle << "," << a->gear;
    }
    file_.write_line(line_.str());
    return file_.status();
  }
  Status close(Context&) override { return file_.close(); }

 private:
  Params p_;
  OutputFile file_;
  std::ostringstream line_;
};

}  // namespace furrow::util

FURROW_REGISTER_NODE(furrow::util::CsvSink, "util.csv_sink")
