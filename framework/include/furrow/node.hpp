// SPDX-License-Identifier: Apache-2.0
#pragma once
// The node contract and the Node base class.
//
// A node type declares its contract once, in a static `declare()` function: typed input and
// output ports, parameters bound to members of its Params struct, whether it is a source, whether
// it may run concurrently with itself, and its default input policy. The framework validates graphs
// against the contract, fills Params, prints `furrow nodes` from it, and wires ports by it.
//
//   class Scale : public furrow::Node {
//    public:
//     struct Params { double gain = 1.0; };
//     static constexpr furrow::Input<furrow::msg::Scalar> kIn{"in", "value to scale"};
//     static constexpr furrow::Output<furrow::msg::Scalar> kOut{"out", "gain * in"};
//     static void declare(furrow::Contract<Params>& c) {
//       c.summary("Multiplies a scalar by a gain");
//       c.input(kIn);
//       c.output(kOut);
//       c.param(&Params::gain, "gain", "multiplier").range(-10, 10);
//     }
//     explicit Scale(const Params& p) : p_(p) {}
//     furrow::Status process(const furrow::InputSet& in, furrow::OutputSet& out) override {
//       out.emit(kOut, in.stamp(), furrow::msg::Scalar{p_.gain * in.get(kIn)->value});
//       return furrow::Status::ok();
//     }
//    private:
//     Params p_;
//   };
//   FURROW_REGISTER_NODE(Scale, "util.scale")
//
// Thread safety: a kSerial node (the default) is never called concurrently with itself; a
// kReentrant node's process() may run on several threads at once and must then keep no mutable
// state. open() and close() are always called alone, before the first and after the last
// process()/produce().
#include <cstdint>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "furrow/packet.hpp"
#include "furrow/params.hpp"
#include "furrow/status.hpp"

namespace furrow {

enum class Concurrency { kSerial, kReentrant };
enum class NodeKind { kTransform, kSource };

// How a node with several inputs is fed (chosen per node in YAML, default from the contract):
// - kMerge: one packet at a time, in timestamp order across inputs (EKF: 30 Hz odometry, 5 Hz range);
//   at equal stamps the input declared first goes first.
// - kSync: one call per set of packets with equal timestamps on every input.
// - kLatest: one call per packet on the primary (first) input, with the newest packet seen on each
//   other input (absent until one has arrived).
enum class InputPolicy { kMerge, kSync, kLatest };
enum class RunMode { kReplay, kLive };

const char* to_string(Concurrency c);
const char* to_string(InputPolicy p);
const char* to_string(RunMode m);

// Typed port constants: declare them once as static constexpr members and use them both in
// declare() and in process(), so a port name is written in one place.
template <class T>
struct Input {
  using Type = T;
  const char* name;
  const char* doc;
  bool optional = false;  // may be left unconnected in a graph
};
template <class T>
struct Output {
  using Type = T;
  const char* name;
  const char* doc;
};

struct PortInfo {
  std::string name;
  std::string type;  // message type name, "Any" for any
  std::string doc;
  bool optional = false;
  const void* key = nullptr;  // address of the port constant
  // Outputs only: the name of the string parameter whose value is this port's message type
  // (declared with Contract::output_typed_by; `type` is then "Any" here and resolved per node by
  // the validator into ValidatedNode::output_types).
  std::string type_param;
};

// The type-erased contract, as the framework sees it.
struct ContractInfo {
  std::string type_name;  // e.g. "vo.klt"
  std::string summary;    // one line
  std::string description;
  std::string example;  // a YAML snippet of a node entry
  std::string thesis;   // thesis sections/equations implemented, e.g. "4.2.2"
  NodeKind kind = NodeKind::kTransform;
  Concurrency concurrency = Concurrency::kSerial;
  InputPolicy input_policy = InputPolicy::kMerge;
  std::vector<PortInfo> inputs;
  std::vector<PortInfo> outputs;
  std::vector<ParamInfo> params;

  int input_index(const void* key) const;
  int output_index(const void* key) const;
  int input_index(std::string_view name) const;
  int output_index(std::string_view name) const;
  const ParamInfo* param(std::string_view name) const;
};

// Declares parameters bound to members of S, a struct inside the node's Params object: the
// Params itself (Contract<P> is the scope of P) or a core options struct it holds
// (Contract::with). A member of a base class of S binds too. Defaults are read from a
// default-constructed Params, so the core struct's initializers are the only place they are
// written.
template <class S>
class ParamScope {
 public:
  // `access` maps the Params object the framework fills to the S inside it.
  ParamScope(ContractInfo& info, std::function<S*(void*)> access, std::shared_ptr<void> defaults)
      : info_(&info), access_(std::move(access)), defaults_(std::move(defaults)) {}

  // A member of a parameter type (bool, int, unsigned, double, float, string, lists).
  template <class M, class C>
  ParamBuilder param(M C::*member, const char* name, const char* doc) {
    static_assert(std::is_base_of_v<C, S>, "the member must belong to this scope's struct");
    ParamInfo& p = add(name, doc, ParamTypeOf<M>::kType);
    p.default_value = detail::to_param_value(member_of(defaults_.get()).*member);
    p.assign = [access = access_, member](void* params, const ParamValue& v) {
      detail::from_param_value(v, static_cast<C&>(*access(params)).*member);
    };
    return ParamBuilder(p);
  }
  // A member given in YAML as another type V (cv::Size from an int, radians given in degrees).
  template <class M, class C, class V>
  ParamBuilder param(M C::*member, const char* name, const char* doc, ParamConverter<M, V> conv) {
    static_assert(std::is_base_of_v<C, S>, "the member must belong to this scope's struct");
    ParamInfo& p = add(name, doc, ParamTypeOf<V>::kType);
    p.default_value = detail::to_param_value(conv.to_param(member_of(defaults_.get()).*member));
    p.assign = [access = access_, member, conv](void* params, const ParamValue& v) {
      V value{};
      detail::from_param_value(v, value);
      static_cast<C&>(*access(params)).*member = conv.from_param(value);
    };
    return ParamBuilder(p);
  }
  // An enum member given in YAML by name: a string parameter whose choices are the names, in this
  // order. The member's default must be one of them.
  template <class E, class C, std::enable_if_t<std::is_enum_v<E>, int> = 0>
  ParamBuilder param(E C::*member, const char* name, const char* doc,
                     std::initializer_list<std::pair<const char*, E>> names) {
    static_assert(std::is_base_of_v<C, S>, "the member must belong to this scope's struct");
    ParamInfo& p = add(name, doc, ParamType::kString);
    std::vector<std::pair<std::string, E>> table(names.begin(), names.end());
    const E def = member_of(defaults_.get()).*member;
    bool named = false;
    for (const auto& [n, e] : table) {
      p.choices.push_back(n);
      if (e == def && !named) p.default_value = n;
      named = named || e == def;
    }
    if (!named) {
      throw std::logic_error(info_->type_name + ": the default of parameter '" + name +
                             "' is none of its names");
    }
    p.assign = [access = access_, member, table](void* params, const ParamValue& v) {
      const auto& s = std::get<std::string>(v);  // one of the choices: checked before
      for (const auto& [n, e] : table) {
        if (n == s) static_cast<C&>(*access(params)).*member = e;
      }
    };
    return ParamBuilder(p);
  }
  // The scope of a struct member of S (e.g. the core options a node's Params holds besides its own
  // fields): `c.with(&Params::klt).param(&KltParams::win_size, ...)`.
  template <class T, class C>
  ParamScope<T> with(T C::*member) const {
    static_assert(std::is_base_of_v<C, S>, "the member must belong to this scope's struct");
    return ParamScope<T>(
        *info_,
        [access = access_, member](void* params) -> T* {
          return &(static_cast<C&>(*access(params)).*member);
        },
        defaults_);
  }

 protected:
  ParamInfo& add(const char* name, const char* doc, ParamType type) {
    ParamInfo p;
    p.name = name;
    p.doc = doc;
    p.type = type;
    info_->params.push_back(std::move(p));
    return info_->params.back();
  }
  S& member_of(void* params) const { return *access_(params); }

  ContractInfo* info_;
  std::function<S*(void*)> access_;
  std::shared_ptr<void> defaults_;  // a default-constructed Params
};

template <class P>
class Contract : public ParamScope<P> {
 public:
  explicit Contract(ContractInfo& info)
      : ParamScope<P>(
            info, [](void* p) { return static_cast<P*>(p); }, std::make_shared<P>()) {}

  Contract& summary(std::string s) {
    this->info_->summary = std::move(s);
    return *this;
  }
  Contract& description(std::string s) {
    this->info_->description = std::move(s);
    return *this;
  }
  Contract& example(std::string yaml) {
    this->info_->example = std::move(yaml);
    return *this;
  }
  Contract& thesis(std::string sections) {
    this->info_->thesis = std::move(sections);
    return *this;
  }
  Contract& source() {
    this->info_->kind = NodeKind::kSource;
    return *this;
  }
  Contract& reentrant() {
    this->info_->concurrency = Concurrency::kReentrant;
    return *this;
  }
  Contract& input_policy(InputPolicy p) {
    this->info_->input_policy = p;
    return *this;
  }
  template <class T>
  Contract& input(const Input<T>& port) {
    this->info_->inputs.push_back(PortInfo{
        port.name, std::string(message_type_name<T>()), port.doc, port.optional, &port, {}});
    return *this;
  }
  template <class T>
  Contract& output(const Output<T>& port) {
    this->info_->outputs.push_back(
        PortInfo{port.name, std::string(message_type_name<T>()), port.doc, false, &port, {}});
    return *this;
  }
  // An output whose message type a graph chooses with the string parameter `param` (a network
  // subscriber, a generic reader): `c.output_typed_by(kOut, "type")` and `params: {type: Pose2D}`.
  // The validator type-checks the port's edges with that value as if it were declared; give the
  // parameter `.choices()` (the types the node can produce) so that an unknown name is reported at
  // its file:line:col. Emit with `out.emit(kOut, packet)`; the node must emit that type only.
  Contract& output_typed_by(const Output<AnyMessage>& port, const char* param) {
    this->info_->outputs.push_back(PortInfo{port.name, "Any", port.doc, false, &port, param});
    return *this;
  }
};

// The packets of one call of process(). Which ports are set depends on the input policy.
class InputSet {
 public:
  InputSet(const ContractInfo& contract, const Packet* slots, Timestamp stamp)
      : contract_(&contract), slots_(slots), stamp_(stamp) {}

  // The stamp this call is about: the packet's (merge), the common one (sync), the primary's
  // (latest).
  Timestamp stamp() const { return stamp_; }

  template <class T>
  const T* get(const Input<T>& port) const {
    const Packet* p = packet(port);
    return p ? &p->get<T>() : nullptr;
  }
  template <class T>
  const Packet* packet(const Input<T>& port) const {
    return packet_at(find_index(&port, port.name));
  }
  template <class T>
  bool has(const Input<T>& port) const {
    return packet(port) != nullptr;
  }
  const Packet* packet_at(int index) const {
    if (index < 0 || slots_[index].empty()) return nullptr;
    return &slots_[index];
  }
  std::size_t size() const { return contract_->inputs.size(); }

 private:
  int find_index(const void* key, const char* name) const {
    // Most nodes have one or two inputs: look there first without a call.
    const auto& in = contract_->inputs;
    if (!in.empty() && in[0].key == key) return 0;
    if (in.size() > 1 && in[1].key == key) return 1;
    return index_of(key, name);
  }
  int index_of(const void* key, const char* name) const;
  const ContractInfo* contract_;
  const Packet* slots_;
  Timestamp stamp_;
};

// Where process()/produce() put what they emit. Packets go out in emission order.
class OutputSet {
 public:
  struct Emission {
    std::uint32_t port;
    Packet packet;
  };
  OutputSet(const ContractInfo& contract, std::vector<Emission>& sink)
      : contract_(&contract), sink_(&sink) {}

  template <class T>
  void emit(const Output<T>& port, Timestamp stamp, T value) {
    sink_->push_back(Emission{find_index(&port, port.name), Packet::make<T>(stamp, std::move(value))});
  }
  // Forwards an existing packet (no copy). Precondition: it holds T (any type for an
  // Output<AnyMessage>, e.g. a port declared with Contract::output_typed_by).
  template <class T>
  void emit(const Output<T>& port, Packet packet) {
    if (packet.empty() || (!std::is_same_v<T, AnyMessage> && !packet.holds<T>())) {
      throw PacketTypeError("emit on port '" + std::string(port.name) + "': packet holds '" +
                            std::string(packet.type_name()) + "'");
    }
    sink_->push_back(Emission{find_index(&port, port.name), std::move(packet)});
  }
  std::size_t emitted() const { return sink_->size(); }

 private:
  std::uint32_t find_index(const void* key, const char* name) const {
    const auto& out = contract_->outputs;
    if (!out.empty() && out[0].key == key) return 0;
    if (out.size() > 1 && out[1].key == key) return 1;
    return index_of(key, name);
  }
  std::uint32_t index_of(const void* key, const char* name) const;
  const ContractInfo* contract_;
  std::vector<Emission>* sink_;
};

// What a node may ask of the runtime. Owned by the runtime; valid from open() to close().
class Context {
 public:
  virtual ~Context() = default;
  virtual const std::string& node_id() const = 0;
  virtual const std::string& node_type() const = 0;
  virtual RunMode mode() const = 0;
  // Live mode: how fast recorded sources replay relative to recorded time (1 = recorded pace,
  // 0 = as fast as possible). Replay mode ignores pacing.
  virtual double realtime_factor() const = 0;
  // True once the graph is stopping (Ctrl-C, an error elsewhere, end of data in live mode).
  // Sources that block (camera grab) poll it.
  virtual bool stop_requested() const = 0;
  // The folder of the graph file, to resolve relative paths in parameters.
  virtual const std::filesystem::path& graph_dir() const = 0;
  // How every node resolves a path parameter: absolute as given; relative to the working directory
  // if it, or for a glob or a file still to be written its folder, exists there (paths given on
  // the command line, e.g. --var dataset=data/x); otherwise relative to the graph file's folder
  // (paths written in the graph).
  std::filesystem::path resolve_path(const std::string& path) const {
    const std::filesystem::path p(path);
    if (p.empty() || p.is_absolute()) return p;
    std::error_code ec;
    if (std::filesystem::exists(p, ec)) return p;
    if (p.has_parent_path() && std::filesystem::is_directory(p.parent_path(), ec)) return p;
    return graph_dir() / p;
  }
  // A line on stderr prefixed with the node id; `warning` lines are also counted in --stats.
  virtual void info(const std::string& message) = 0;
  virtual void warning(const std::string& message) = 0;
  // A named counter shown in --stats (e.g. "rejected", "dropped_frames").
  virtual void count(const std::string& counter, std::int64_t delta = 1) = 0;
  // This call produced no usable output, and why: `reason` is a short snake_case key
  // ("no_tracks", "weak_peak"). Call it at most once per process()/produce() call, wherever the
  // node emits a placeholder (zero motion, an empty field) instead of a result. The runtime counts
  // it per node and reason (`degraded.<reason>` in --stats), prints one warning line when a node
  // degrades on more than a small share of its calls (RunOptions::degraded_warn_share, 5 %), says
  // in the end-of-run summary how many calls had no usable output and why, and fails the run when
  // asked to (`furrow run --max-degraded`, graph key `max_degraded`). Not for the start of a
  // stream (the first frame has nothing to compare with) nor for inputs the node drops on purpose.
  // Appended in ABI 2.1 (docs/plugin_abi.md); the default counts it like count().
  virtual void degraded(std::string_view reason) { count("degraded." + std::string(reason)); }
};

class Node {
 public:
  virtual ~Node() = default;
  virtual Status open(Context& /*ctx*/) { return Status::ok(); }
  // Transform nodes and sinks: one call per input set (see InputPolicy).
  virtual Status process(const InputSet& /*in*/, OutputSet& /*out*/) {
    return Status::error("this node takes no inputs");
  }
  // Sources: emit the next batch (usually all packets of one timestamp). Return end_of_stream()
  // when exhausted. In replay mode the runtime merges batches of all sources by timestamp.
  virtual Status produce(OutputSet& /*out*/) { return Status::end_of_stream(); }
  // Always called once at the end, also after an error elsewhere: flush and close files here.
  virtual Status close(Context& /*ctx*/) { return Status::ok(); }
};

// A registered node type: its contract and how to make its Params and instances.
struct NodeTypeInfo {
  ContractInfo contract;
  std::function<std::shared_ptr<void>()> make_params;  // default-constructed Params
  // Builds a node from filled Params. May throw (e.g. a file named in the params is unreadable);
  // the runtime catches and reports with the node id.
  std::function<std::unique_ptr<Node>(const void* params)> create;
  // Optional, for a type whose ports and parameters depend on the values of its own parameters
  // (python.node: the Python class it runs declares them). The validator fills the parameters this
  // contract declares, calls `specialize` with their values and the graph file's folder, and
  // validates the node against the returned type (its contract must repeat these parameters),
  // which also makes and creates it. Throws std::exception with a message naming what is wrong;
  // the validator reports it at the node. Empty for ordinary types.
  std::function<std::shared_ptr<const NodeTypeInfo>(
      const std::map<std::string, ParamValue>& values, const std::filesystem::path& graph_dir)>
      specialize;
};

template <class N>
NodeTypeInfo make_node_type(const char* type_name) {
  using P = typename N::Params;
  NodeTypeInfo t;
  t.contract.type_name = type_name;
  Contract<P> c(t.contract);
  N::declare(c);
  t.make_params = [] { return std::static_pointer_cast<void>(std::make_shared<P>()); };
  t.create = [](const void* p) -> std::unique_ptr<Node> {
    return std::make_unique<N>(*static_cast<const P*>(p));
  };
  return t;
}

}  // namespace furrow
