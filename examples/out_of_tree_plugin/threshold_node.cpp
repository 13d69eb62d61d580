// SPDX-License-Identifier: Apache-2.0
// example.threshold: passes Scalars at or above a threshold, counts the others.
// Shows everything a plugin needs: contract, Params, process(), registration.
#include <furrow/messages.hpp>
#include <furrow/plugin.hpp>

namespace example {

class Threshold : public furrow::Node {
 public:
  struct Params {
    double threshold = 0.0;
  };
  static constexpr furrow::Input<furrow::msg::Scalar> kIn{"in", "values to test"};
  static constexpr furrow::Output<furrow::msg::Scalar> kOut{"out", "values >= threshold"};
  static void declare(furrow::Contract<Params>& c) {
    c.summary("Passes Scalars at or above a threshold (out-of-tree example)");
    c.input(kIn);
    c.output(kOut);
    c.param(&Params::threshold, "threshold", "smallest value passed on");
  }
  explicit Threshold(const Params& p) : p_(p) {}
  furrow::Status open(furrow::Context& ctx) override {
    ctx_ = &ctx;
    return furrow::Status::ok();
  }
  furrow::Status process(const furrow::InputSet& in, furrow::OutputSet& out) override {
    if (in.get(kIn)->value >= p_.threshold) {
      out.emit(kOut, *in.packet(kIn));
    } else {
      ctx_->count("below_threshold");
    }
    return furrow::Status::ok();
  }

 private:
  Params p_;
  furrow::Context* ctx_ = nullptr;
};

}  // namespace example

FURROW_REGISTER_NODE(example::Threshold, "example.threshold")
