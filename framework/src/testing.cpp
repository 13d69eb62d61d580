// SPDX-License-Identifier: Apache-2.0
#include "furrow/testing.hpp"

#include <algorithm>
#include <iostream>

#include "input_assembler.hpp"

namespace furrow::testing {

namespace {
class HarnessContext final : public Context {
 public:
  std::string id = "harness", type;
  std::filesystem::path dir = std::filesystem::current_path();
  bool stop = false;
  std::map<std::string, std::int64_t> counters;
  std::vector<std::string> warnings;
  const std::string& node_id() const override { return id; }
  const std::string& node_type() const override { return type; }
  RunMode mode() const override { return RunMode::kReplay; }
  double realtime_factor() const override { return 0.0; }
  bool stop_requested() const override { return stop; }
  const std::filesystem::path& graph_dir() const override { return dir; }
  void info(const std::string& m) override { std::cerr << "[harness] " << m << "\n"; }
  void warning(const std::string& m) override {
    warnings.push_back(m);
    ++counters["warnings"];
  }
  void count(const std::string& c, std::int64_t d) override { counters[c] += d; }
  void degraded(std::string_view reason) override { ++degraded_reasons[std::string(reason)]; }
  std::map<std::string, std::int64_t> degraded_reasons;
};
}  // namespace

struct HarnessBase::Impl {
  const NodeTypeInfo* type = nullptr;
  std::shared_ptr<void> params;
  std::map<std::string, ParamValue> values;
  std::unique_ptr<Node> node;
  HarnessContext ctx;
  InputPolicy policy = InputPolicy::kMerge;
  detail::InputAssembler assembler;
  std::vector<std::pair<std::size_t, Packet>> pushed;
  std::vector<std::vector<Packet>> outputs;
  bool opened = false;

  Status absorb(Status st, std::vector<OutputSet::Emission>& out) {
    for (auto& e : out) outputs[e.port].push_back(std::move(e.packet));
    out.clear();
    return st;
  }
};

HarnessBase::HarnessBase(const NodeTypeInfo& type, const std::string& params_yaml)
    : impl_(std::make_unique<Impl>()) {
  impl_->type = &type;
  impl_->ctx.type = type.contract.type_name;
  impl_->params = make_params_from_yaml(type, params_yaml, type.contract.type_name + " params",
                                        &impl_->values);
  impl_->policy = type.contract.input_policy;
  impl_->outputs.resize(type.contract.outputs.size());
}

HarnessBase::~HarnessBase() {
  if (impl_ && impl_->opened) close();
}

void HarnessBase::set_input_policy(InputPolicy policy) { impl_->policy = policy; }
void HarnessBase::request_stop() { impl_->ctx.stop = true; }
const std::map<std::string, std::int64_t>& HarnessBase::counters() const { return impl_->ctx.counters; }
const std::vector<std::string>& HarnessBase::warnings() const { return impl_->ctx.warnings; }
const std::map<std::string, std::int64_t>& HarnessBase::degraded() const {
  return impl_->ctx.degraded_reasons;
}
std::int64_t HarnessBase::degraded(const std::string& reason) const {
  const auto it = impl_->ctx.degraded_reasons.find(reason);
  return it == impl_->ctx.degraded_reasons.end() ? 0 : it->second;
}
const std::map<std::string, ParamValue>& HarnessBase::param_values() const { return impl_->values; }

Node& HarnessBase::node() {
  if (!impl_->node) throw std::logic_error("NodeHarness: call open() first");
  return *impl_->node;
}

Status HarnessBase::open() {
  try {
    impl_->node = impl_->type->create(impl_->params.get());
  } catch (const std::exception& e) {
    return Status::error(std::string("cannot be created: ") + e.what());
  }
  impl_->assembler = detail::InputAssembler(impl_->type->contract.inputs.size(), impl_->policy, {});
  Status st = impl_->node->open(impl_->ctx);
  impl_->opened = st.is_ok();
  return st;
}

void HarnessBase::push(const std::string& input_port, Packet packet) {
  const int i = impl_->type->contract.input_index(std::string_view(input_port));
  if (i < 0) throw std::invalid_argument("no input port '" + input_port + "'");
  const std::string& want = impl_->type->contract.inputs[i].type;
  if (want != "Any" && packet.type_name() != want) {
    throw std::invalid_argument("input '" + input_port + "' takes " + want + ", not " +
                                std::string(packet.type_name()));
  }
  impl_->pushed.emplace_back(static_cast<std::size_t>(i), std::move(packet));
}

Status HarnessBase::run() {
  if (!impl_->opened) return Status::error("NodeHarness: open() first");
  // Packets arrive in stamp order (pushes with equal stamps keep their order), and for sync and
  // latest each is offered before the next arrives, as in a replay.
  std::stable_sort(impl_->pushed.begin(), impl_->pushed.end(),
                   [](const auto& a, const auto& b) { return a.second.stamp() < b.second.stamp(); });
  std::vector<std::pair<std::size_t, Packet>> pushed;
  pushed.swap(impl_->pushed);
  std::vector<Packet> slots;
  Timestamp stamp = 0;
  std::vector<OutputSet::Emission> out;
  const ContractInfo& c = impl_->type->contract;
  auto drain = [&]() -> Status {
    while (impl_->assembler.pop(slots, stamp)) {
      Status st;
      try {
        InputSet in(c, slots.data(), stamp);
        OutputSet os(c, out);
        st = impl_->node->process(in, os);
      } catch (const std::exception& e) {
        st = Status::error(std::string("threw: ") + e.what());
      }
      st = impl_->absorb(st, out);
      if (!st.is_ok()) return st;
    }
    return Status::ok();
  };
  for (auto& [i, p] : pushed) {
    impl_->assembler.push(i, std::move(p));
    if (impl_->policy != InputPolicy::kMerge) {
      Status st = drain();
      if (!st.is_ok()) return st;
    }
  }
  return drain();
}

Status HarnessBase::produce(std::size_t max_batches) {
  if (!impl_->opened) return Status::error("NodeHarness: open() first");
  std::vector<OutputSet::Emission> out;
  const ContractInfo& c = impl_->type->contract;
  for (std::size_t k = 0; k < max_batches; ++k) {
    Status st;
    try {
      OutputSet os(c, out);
      st = impl_->node->produce(os);
    } catch (const std::exception& e) {
      st = Status::error(std::string("threw: ") + e.what());
    }
    st = impl_->absorb(st, out);
    if (st.is_end_of_stream()) return Status::ok();
    if (!st.is_ok()) return st;
  }
  return Status::ok();
}

Status HarnessBase::close() {
  if (!impl_->opened) return Status::ok();
  impl_->opened = false;
  try {
    return impl_->node->close(impl_->ctx);
  } catch (const std::exception& e) {
    return Status::error(std::string("close() threw: ") + e.what());
  }
}

std::vector<Packet> HarnessBase::outputs(const std::string& output_port) const {
  const int i = impl_->type->contract.output_index(std::string_view(output_port));
  if (i < 0) throw std::invalid_argument("no output port '" + output_port + "'");
  return impl_->outputs[i];
}

}  // namespace furrow::testing
