// SPDX-License-Identifier: Apache-2.0
// util.pass: forwards every Scalar packet unchanged (no copy). The unit of per-hop overhead in
// bench/bench_executor.cpp.
#include "furrow/msg/plain.hpp"
#include "furrow/plugin.hpp"

namespace furrow::util {

class Pass : public Node {
 public:
  struct Params {};
  static constexpr Input<msg::Scalar> kIn{"in", "any Scalar"};
  static constexpr Output<msg::Scalar> kOut{"out", "the same packet"};
  static void declare(Contract<Params>& c) {
    c.summary("Forwards Scalar packets unchanged").reentrant();
    c.input(kIn);
    c.output(kOut);
  }
  explicit Pass(const Params&) {}
  Status process(const InputSet& in, OutputSet& out) override {
    out.emit(kOut, *in.packet(kIn));
    return Status::ok();
  }
};

}  // namespace furrow::util

FURROW_REGISTER_NODE(furrow::util::Pass, "util.pass")
