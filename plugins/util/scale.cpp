// SPDX-License-Identifier: Apache-2.0
// util.scale: out = gain * in + offset.
#include "furrow/msg/plain.hpp"
#include "furrow/plugin.hpp"

namespace furrow::util {

class Scale : public Node {
 public:
  struct Params {
    double gain = 1.0;
    double offset = 0.0;
  };
  static constexpr Input<msg::Scalar> kIn{"in", "value"};
  static constexpr Output<msg::Scalar> kOut{"out", "gain * value + offset, same stamp"};
  static void declare(Contract<Params>& c) {
    c.summary("Affine map of a Scalar: gain * x + offset");
    c.input(kIn);
    c.output(kOut);
    c.param(&Params::gain, "gain", "multiplier");
    c.param(&Params::offset, "offset", "added after the multiplication");
  }
  explicit Scale(const Params& p) : p_(p) {}
  Status process(const InputSet& in, OutputSet& out) override {
    out.emit(kOut, in.stamp(), msg::Scalar{p_.gain * in.get(kIn)->value + p_.offset});
    return Status::ok();
  }

 private:
  Params p_;
};

}  // namespace furrow::util

FURROW_REGISTER_NODE(furrow::util::Scale, "util.scale")
