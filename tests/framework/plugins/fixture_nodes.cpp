// SPDX-License-Identifier: Apache-2.0
// A node type for the loader tests: out = 2 * in. Built into several fixture plugins (good, other
// ABI major, newer ABI minor, duplicate type name), each with its own compile definitions.
#include "furrow/messages.hpp"
#include "furrow/plugin.hpp"

#ifndef FIXTURE_TYPE_NAME
#define FIXTURE_TYPE_NAME "fixture.double"
#endif

namespace fixture {

class Double : public furrow::Node {
 public:
  struct Params {
    double gain = 2.0;
  };
  static constexpr furrow::Input<furrow::msg::Scalar> kIn{"in", "value"};
  static constexpr furrow::Output<furrow::msg::Scalar> kOut{"out", "gain * value"};
  static void declare(furrow::Contract<Params>& c) {
    c.summary("Loader test fixture: multiplies by gain");
    c.input(kIn);
    c.output(kOut);
    c.param(&Params::gain, "gain", "multiplier");
  }
  explicit Double(const Params& p) : p_(p) {}
  furrow::Status process(const furrow::InputSet& in, furrow::OutputSet& out) override {
    out.emit(kOut, in.stamp(), furrow::msg::Scalar{p_.gain * in.get(kIn)->value});
    return furrow::Status::ok();
  }

 private:
  Params p_;
};

}  // namespace fixture

FURROW_REGISTER_NODE(fixture::Double, FIXTURE_TYPE_NAME)
