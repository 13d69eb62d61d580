// SPDX-License-Identifier: Apache-2.0
// util.mux: two Scalar inputs into one output. With the default `merge` policy it forwards packets
// one at a time in timestamp order; with `sync` it emits a + b for equal stamps; with `latest` it
// emits a + (newest b, or 0 before the first b).
#include "furrow/msg/plain.hpp"
#include "furrow/plugin.hpp"

namespace furrow::util {

class Mux : public Node {
 public:
  struct Params {};
  static constexpr Input<msg::Scalar> kA{"a", "first input (primary for `latest`)"};
  static constexpr Input<msg::Scalar> kB{"b", "second input", true};
  static constexpr Output<msg::Scalar> kOut{"out", "merge: each input packet; sync/latest: a + b"};
  static void declare(Contract<Params>& c) {
    c.summary("Combines two Scalar streams (shows the input policies)");
    c.input(kA);
    c.input(kB);
    c.output(kOut);
  }
  explicit Mux(const Params&) {}
  Status process(const InputSet& in, OutputSet& out) override {
    const msg::Scalar* a = in.get(kA);
    const msg::Scalar* b = in.get(kB);
    if (a && b) {
      out.emit(kOut, in.stamp(), msg::Scalar{a->value + b->value});
    } else {
      out.emit(kOut, *(a ? in.packet(kA) : in.packet(kB)));
    }
    return Status::ok();
  }
};

}  // namespace furrow::util

FURROW_REGISTER_NODE(furrow::util::Mux, "util.mux")
