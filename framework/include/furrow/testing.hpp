// SPDX-License-Identifier: Apache-2.0
#pragma once
// Single-node test harness: build one node from a YAML params snippet, push packets, run, read
// what it emitted. No TBB, no dlopen, same input policies as the runtime.
//
//   furrow::testing::NodeHarness<Scale> h("gain: 2.0");
//   ASSERT_TRUE(h.open());
//   h.push(Scale::kIn, furrow::Packet::make(10, furrow::msg::Scalar{3.0}));
//   ASSERT_TRUE(h.run());
//   EXPECT_EQ(h.values(Scale::kOut)[0].value, 6.0);
#include <memory>
#include <string>
#include <vector>

#include "furrow/graph.hpp"
#include "furrow/node.hpp"

namespace furrow::testing {

class HarnessBase {
 public:
  // Throws GraphError for bad params.
  HarnessBase(const NodeTypeInfo& type, const std::string& params_yaml);
  ~HarnessBase();
  HarnessBase(const HarnessBase&) = delete;
  HarnessBase& operator=(const HarnessBase&) = delete;

  Status open();
  void push(const std::string& input_port, Packet packet);
  // Runs process() on everything pushed so far, in the node's input-policy order.
  Status run();
  // Sources: calls produce() until end of stream or `max_batches`.
  Status produce(std::size_t max_batches = static_cast<std::size_t>(-1));
  Status close();

  std::vector<Packet> outputs(const std::string& output_port) const;
  const std::map<std::string, std::int64_t>& counters() const;
  const std::vector<std::string>& warnings() const;
  // Context::degraded() calls per reason, and one reason's count (0 if never reported).
  const std::map<std::string, std::int64_t>& degraded() const;
  std::int64_t degraded(const std::string& reason) const;
  void set_input_policy(InputPolicy policy);
  void request_stop();
  Node& node();
  const std::map<std::string, ParamValue>& param_values() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

template <class N>
class NodeHarness : public HarnessBase {
 public:
  explicit NodeHarness(const std::string& params_yaml = "", const char* type_name = "test.node")
      : HarnessBase(type_info(type_name), params_yaml) {}

  template <class T>
  void push(const Input<T>& port, Packet packet) {
    HarnessBase::push(port.name, std::move(packet));
  }
  template <class T>
  void push(const Input<T>& port, Timestamp stamp, T value) {
    HarnessBase::push(port.name, Packet::make<T>(stamp, std::move(value)));
  }
  using HarnessBase::push;
  template <class T>
  std::vector<Packet> outputs(const Output<T>& port) const {
    return HarnessBase::outputs(port.name);
  }
  using HarnessBase::outputs;
  template <class T>
  std::vector<T> values(const Output<T>& port) const {
    std::vector<T> v;
    for (const Packet& p : HarnessBase::outputs(port.name)) v.push_back(p.get<T>());
    return v;
  }
  N& get() { return static_cast<N&>(node()); }

 private:
  static const NodeTypeInfo& type_info(const char* type_name) {
    static const NodeTypeInfo info = make_node_type<N>(type_name);
    return info;
  }
};

}  // namespace furrow::testing
