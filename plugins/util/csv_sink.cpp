// util.csv_sink: writes every packet it receives as a CSV line `stamp_ns,type,values...`.
// Scalars write their value, poses x,y,theta; other types only their name. Flushed at close,
// also when the graph stops on an error elsewhere.
#include <filesystem>
#include <fstream>
#include <iomanip>

#include "furrow/messages.hpp"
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
    std::filesystem::path path(p_.path);
    if (path.has_parent_path()) {
      std::error_code ec;
      std::filesystem::create_directories(path.parent_path(), ec);
    }
    file_.open(path);
    if (!file_) return Status::error("cannot write '" + p_.path + "'");
    file_ << std::setprecision(17);
    if (p_.header) file_ << "stamp_ns,type,value\n";
    return Status::ok();
  }
  Status process(const InputSet& in, OutputSet&) override {
    const Packet& p = *in.packet(kIn);
    file_ << p.stamp() << "," << p.type_name();
    if (const auto* s = p.get_if<msg::Scalar>()) file_ << "," << s->value;
    if (const auto* q = p.get_if<msg::Pose2D>()) file_ << "," << q->x << "," << q->y << "," << q->theta;
    file_ << "\n";
    if (!file_) return Status::error("write to '" + p_.path + "' failed");
    return Status::ok();
  }
  Status close(Context&) override {
    file_.flush();
    const bool ok = static_cast<bool>(file_);
    file_.close();
    return ok ? Status::ok() : Status::error("flushing '" + p_.path + "' failed");
  }

 private:
  Params p_;
  std::ofstream file_;
};

}  // namespace furrow::util

FURROW_REGISTER_NODE(furrow::util::CsvSink, "util.csv_sink")
