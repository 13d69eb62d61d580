// SPDX-License-Identifier: Apache-2.0
// util.sleep: forwards Scalars after busy-waiting or sleeping a fixed time: a stand-in for a slow
// node when testing queue policies and back-pressure.
#include <chrono>
#include <thread>

#include "furrow/msg/plain.hpp"
#include "furrow/plugin.hpp"

namespace furrow::util {

class Sleep : public Node {
 public:
  struct Params {
    double duration_s = 0.001;
  };
  static constexpr Input<msg::Scalar> kIn{"in", "value"};
  static constexpr Output<msg::Scalar> kOut{"out", "the same packet, later"};
  static void declare(Contract<Params>& c) {
    c.summary("Forwards Scalars after a fixed delay (simulates a slow node)");
    c.input(kIn);
    c.output(kOut);
    c.param(&Params::duration_s, "duration_s", "time spent per packet").range(0, 10).unit("s");
  }
  explicit Sleep(const Params& p) : p_(p) {}
  Status process(const InputSet& in, OutputSet& out) override {
    std::this_thread::sleep_for(std::chrono::duration<double>(p_.duration_s));
    out.emit(kOut, *in.packet(kIn));
    return Status::ok();
  }

 private:
  Params p_;
};

}  // namespace furrow::util

FURROW_REGISTER_NODE(furrow::util::Sleep, "util.sleep")
