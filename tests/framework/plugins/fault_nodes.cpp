// SPDX-License-Identifier: Apache-2.0
// Fixture plugin "faults" for the crash-isolation tests (tests/framework/test_faults.cpp): node
// types that misbehave on purpose, the way broken plugin code does.
//   fault.fail   Scalar in -> out; at call `at` (0-based) does `how`: segv, abort, exit, hang,
//                error, throw_int; `marker`: a file created just before (to know it got there)
//   fault.open   sink whose open() or close() (`where`) throws an int
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <fstream>
#include <thread>

#include "furrow/messages.hpp"
#include "furrow/plugin.hpp"

namespace fixture {

class Fail : public furrow::Node {
 public:
  struct Params {
    std::int64_t at = 5;
    std::string how = "segv";
    std::string marker;
  };
  static constexpr furrow::Input<furrow::msg::Scalar> kIn{"in", "value"};
  static constexpr furrow::Output<furrow::msg::Scalar> kOut{"out", "the same value"};
  static void declare(furrow::Contract<Params>& c) {
    c.summary("Fault fixture: misbehaves at call `at`");
    c.input(kIn);
    c.output(kOut);
    c.param(&Params::at, "at", "0-based call that misbehaves").min(0);
    c.param(&Params::how, "how", "what it does")
        .choices({"segv", "abort", "exit", "hang", "error", "throw_int"});
    c.param(&Params::marker, "marker", "file created just before misbehaving");
  }
  explicit Fail(const Params& p) : p_(p) {}
  furrow::Status process(const furrow::InputSet& in, furrow::OutputSet& out) override {
    if (calls_++ == p_.at) {
      if (!p_.marker.empty()) std::ofstream(p_.marker) << "here\n";
      if (p_.how == "segv") {
        volatile int* volatile null = nullptr;  // read at run time: a real fault
        *null = 1;
      }
      if (p_.how == "abort") std::abort();
      if (p_.how == "exit") std::exit(0);
      if (p_.how == "hang") {
        for (;;) pause();  // never returns, ignores stop requests
      }
      if (p_.how == "throw_int") throw 42;
      return furrow::Status::error("failing on purpose");
    }
    out.emit(kOut, *in.packet(kIn));
    return furrow::Status::ok();
  }

 private:
  Params p_;
  std::int64_t calls_ = 0;
};

class ThrowingSink : public furrow::Node {
 public:
  struct Params {
    std::string where = "open";
  };
  static constexpr furrow::Input<furrow::msg::Scalar> kIn{"in", "value"};
  static void declare(furrow::Contract<Params>& c) {
    c.summary("Fault fixture: open() or close() throws an int");
    c.input(kIn);
    c.param(&Params::where, "where", "which call throws").choices({"open", "close"});
  }
  explicit ThrowingSink(const Params& p) : p_(p) {}
  furrow::Status open(furrow::Context&) override {
    if (p_.where == "open") throw 7;
    return furrow::Status::ok();
  }
  furrow::Status process(const furrow::InputSet&, furrow::OutputSet&) override {
    return furrow::Status::ok();
  }
  furrow::Status close(furrow::Context&) override {
    if (p_.where == "close") throw 7;
    return furrow::Status::ok();
  }

 private:
  Params p_;
};

}  // namespace fixture

FURROW_REGISTER_NODE(fixture::Fail, "fault.fail")
FURROW_REGISTER_NODE(fixture::ThrowingSink, "fault.open")
FURROW_PLUGIN("faults")
