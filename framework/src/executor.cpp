// SPDX-License-Identifier: Apache-2.0
// The executor: a validated graph on a oneTBB flow graph. Design in docs/threading.md.
//
// Every Furrow node becomes a tbb::flow::function_node<Token> (sources: a broadcast_node, connected
// with make_edge to their successors). What flows is a Token: the packets one node emitted while
// handling one *epoch*. An epoch is one batch injected by a source. A node's body does not spawn
// a task for the last token it emits: the same thread goes on with that successor's handling
// (like TBB's task bypass, without the task); other tokens are put to their successors' nodes.
//
// Replay mode: a scheduler on the calling thread pulls batches from all sources, always injecting
// the one with the smallest timestamp (ties: graph order). A node handles epochs strictly in
// epoch order, and an epoch only once every predecessor that the epoch's source reaches has sent
// its token for it, so what a node sees does not depend on thread timing: outputs are
// bit-identical for any thread count. Nodes still pipeline: node B handles epoch 7 while node A
// handles epoch 8.
//
// Live mode: every source runs on its own thread, packets are handled as they arrive, per-edge
// queues apply `fifo` (bounded: sources wait when a queue downstream is full) or `latest`
// (stale packets dropped and counted).
#include "furrow/executor.hpp"

#include <nlohmann/json.hpp>

#include <tbb/flow_graph.h>
#include <tbb/global_control.h>
#include <tbb/spin_mutex.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <linux/membarrier.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include "crash_context.hpp"
#include "furrow/output_file.hpp"
#include "input_assembler.hpp"
#include "run_link.hpp"

namespace furrow {
namespace {

using Clock = std::chrono::steady_clock;

// The clock of "stuck for N s" (Runtime::now_ns_): coarse, the kernel's last tick. Calls read the
// watchdog's copy instead of a clock (on a VM a precise clock_gettime per call was 17 % of a
// pass-through hop under perf).
std::int64_t coarse_now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC_COARSE, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

using Emissions = std::vector<OutputSet::Emission>;

// Asymmetric fences (membarrier(2), Linux 4.14): the frequent side pays a compiler barrier, the
// rare side a system call that runs a full barrier on every thread of the process. Without
// membarrier (older kernel, a seccomp filter) both sides use a real fence.
bool asymmetric_fences() {
  static const bool ok = [] {
    const long q = syscall(SYS_membarrier, MEMBARRIER_CMD_QUERY, 0);
    if (q < 0 || !(q & MEMBARRIER_CMD_PRIVATE_EXPEDITED)) return false;
    return syscall(SYS_membarrier, MEMBARRIER_CMD_REGISTER_PRIVATE_EXPEDITED, 0) == 0;
  }();
  return ok;
}
const bool kAsymmetricAtLoad = asymmetric_fences();  // registered before any run starts threads

inline void light_fence() {
  if (kAsymmetricAtLoad) std::atomic_signal_fence(std::memory_order_seq_cst);
  else std::atomic_thread_fence(std::memory_order_seq_cst);
}

void heavy_fence() {
  if (kAsymmetricAtLoad) {
    if (syscall(SYS_membarrier, MEMBARRIER_CMD_PRIVATE_EXPEDITED, 0) == 0) return;
    // A fork()ed child starts unregistered (the kernel clears it with the new address space);
    // registering now is enough, the light side never depended on it.
    if (syscall(SYS_membarrier, MEMBARRIER_CMD_REGISTER_PRIVATE_EXPEDITED, 0) == 0 &&
        syscall(SYS_membarrier, MEMBARRIER_CMD_PRIVATE_EXPEDITED, 0) == 0) {
      return;
    }
  }
  std::atomic_thread_fence(std::memory_order_seq_cst);
}

// What one node emitted for one epoch. A single packet (the common case) travels inline, so a
// hop costs no allocation; more go in a shared vector.
struct Token {
  std::uint64_t epoch = 0;
  int from = -1;
  std::uint32_t count = 0;
  OutputSet::Emission one{0, Packet()};
  std::shared_ptr<const Emissions> many;

  template <class F>
  void for_each(F&& f) const {
    if (count == 1) {
      f(one);
    } else if (many) {
      for (const auto& e : *many) f(e);
    }
  }
};

// Which source injected each epoch. Written by the scheduler before the epoch's first token
// exists, read by nodes afterwards; fixed-size chunks so readers never see a reallocation.
class EpochLog {
 public:
  static constexpr std::size_t kChunkBits = 16;
  static constexpr std::size_t kChunk = std::size_t{1} << kChunkBits;
  static constexpr std::size_t kMaxChunks = std::size_t{1} << 16;
  EpochLog() : chunks_(kMaxChunks) {}
  void append(std::uint64_t epoch, int source) {
    const std::size_t c = epoch >> kChunkBits;
    if (c >= kMaxChunks) throw std::runtime_error("replay exceeds 2^32 batches");
    if (!chunks_[c]) chunks_[c] = std::make_unique<std::int32_t[]>(kChunk);
    chunks_[c][epoch & (kChunk - 1)] = source;
    published_.store(epoch + 1, std::memory_order_release);
  }
  std::uint64_t published() const { return published_.load(std::memory_order_acquire); }
  int source(std::uint64_t epoch) const { return chunks_[epoch >> kChunkBits][epoch & (kChunk - 1)]; }

 private:
  std::vector<std::unique_ptr<std::int32_t[]>> chunks_;
  std::atomic<std::uint64_t> published_{0};
};

struct TraceEvent {
  int node;
  std::int64_t start_ns, dur_ns;
  Timestamp stamp;
  unsigned thread;
};

class Runtime;

class RuntimeNode final : public Context {
 public:
  RuntimeNode(Runtime& rt, int index, const ValidatedNode& vn);

  // Context
  const std::string& node_id() const override { return vn_->id; }
  const std::string& node_type() const override { return contract_->type_name; }
  RunMode mode() const override;
  double realtime_factor() const override;
  bool stop_requested() const override;
  const std::filesystem::path& graph_dir() const override;
  void info(const std::string& message) override;
  void warning(const std::string& message) override;
  void count(const std::string& counter, std::int64_t delta) override;
  void degraded(std::string_view reason) override;

  Runtime& rt_;
  const int index_;
  const ValidatedNode* vn_;
  const ContractInfo* contract_;
  std::shared_ptr<void> library_;  // keeps the plugin loaded while node_ lives
  std::unique_ptr<Node> node_;
  bool is_source_ = false;
  bool opened_ = false;

  // Wiring (filled by Runtime::build).
  struct InEdge {
    int from_port, to_port;
  };
  std::vector<std::pair<int, std::vector<InEdge>>> in_edges_;  // forward predecessor -> ports
  std::vector<InEdge>& edges_from(int pred) {
    for (auto& [p, list] : in_edges_) {
      if (p == pred) return list;
    }
    in_edges_.emplace_back(pred, std::vector<InEdge>{});
    return in_edges_.back().second;
  }
  std::vector<std::pair<int, InEdge>> feedback_out_;  // (target node, ports) of feedback edges
  std::vector<RuntimeNode*> successors_;              // forward successors, once each
  std::vector<int> need_;                              // per source: forward preds it reaches
  // Live: packets waiting in each input lane (updated under mu_), for back-pressure.
  std::unique_ptr<std::atomic<std::size_t>[]> lane_depth_;
  void publish_depth() {
    std::size_t total = 0;
    for (std::size_t i = 0; i < contract_->inputs.size(); ++i) {
      const std::size_t d = assembler_.depth(i);
      lane_depth_[i].store(d, std::memory_order_relaxed);
      total += d;
    }
    max_queue_ = std::max(max_queue_, total);
  }
  // Live, reentrant nodes: calls run concurrently, but what they emit is sent in the order their
  // inputs were taken (tickets), so packets of one source never overtake each other downstream.
  std::uint64_t next_ticket_ = 0;  // under mu_
  std::mutex reorder_mu_;
  std::uint64_t next_send_ = 0;  // under reorder_mu_
  std::map<std::uint64_t, Emissions> reorder_;
  // Calls in progress (open/process/produce/close), so that a drain timeout can tell which nodes
  // are stuck and which may be closed; closed_ refuses later calls (see Runtime::abandon).
  std::atomic<int> active_{0};
  std::atomic<bool> closed_{false};
  std::atomic<bool> close_claimed_{false};
  std::atomic<Timestamp> active_stamp_{0};
  std::atomic<std::int64_t> active_since_ns_{0};
  std::atomic<const char*> active_what_{""};
  bool enter(const char* what, Timestamp stamp);
  void leave();
  // Replay: the epoch being handled (busy_ holder); kNoEpoch before the first.
  std::uint64_t current_epoch_ = detail::kNoEpoch;

  // TBB nodes.
  // Non-sources: one function_node, its input; tokens are put to it by the predecessors (see
  // Outbox). Sources: a broadcast_node the scheduler puts into.
  using Tbb = tbb::flow::function_node<Token>;
  std::unique_ptr<Tbb> tbb_;
  std::unique_ptr<tbb::flow::broadcast_node<Token>> source_out_;

  // Gathering and handling.
  tbb::spin_mutex mu_;
  std::atomic<std::uint64_t> park_seq_{0};  // tokens parked so far (written under mu_)
  std::uint64_t drained_seq_ = 0;           // park_seq_ the worker has looked at (busy_ holder)
  std::atomic<std::int64_t> parked_{0};     // tokens in the ring now (written under mu_)
  // Replay: tokens of epochs not handled yet; ring_[k] holds epoch next_epoch_ + k.
  struct Slot {
    int count = 0;
    Token first;
    std::vector<Token> rest;
  };
  // Circular: slot of epoch e is ring_[e & ring_mask_]; grows (doubling) under mu_ if needed.
  std::vector<Slot> ring_;
  std::size_t ring_mask_ = 0;
  // Lock-free ring, for nodes with at most one token per epoch (one forward predecessor). At
  // most replay_window epochs are in flight (the scheduler waits after that many), so a fixed ring
  // of that size never has two parked epochs on one slot. A parker fills `token`, then sets `full`;
  // the busy_ holder takes it. next_epoch_ is then only touched by the busy_ holder.
  struct LfSlot {
    std::atomic<bool> full{false};
    Token token;
  };
  bool lock_free_ = false;
  bool uniform_need_ = false;  // every source reaches this node: no epoch is ever skipped
  std::unique_ptr<LfSlot[]> lf_ring_;
  std::size_t lf_mask_ = 0;
  std::atomic<std::uint64_t> lf_end_{0};  // one past the newest parked epoch (stats only)
  std::uint64_t taken_ = 0;               // tokens taken out of lf_ring_ (busy_ holder)
  std::uint64_t ring_end_ = 0;  // one past the newest epoch with a token
  Slot& slot_of(std::uint64_t epoch) { return ring_[epoch & ring_mask_]; }
  void ensure_ring(std::uint64_t epoch) {
    if (epoch < next_epoch_ + ring_.size()) return;
    std::size_t size = std::max<std::size_t>(ring_.size() * 2, 64);
    while (epoch >= next_epoch_ + size) size *= 2;
    std::vector<Slot> grown(size);
    for (std::uint64_t e = next_epoch_; e < ring_end_; ++e) grown[e & (size - 1)] = std::move(slot_of(e));
    ring_ = std::move(grown);
    ring_mask_ = size - 1;
  }
  std::uint64_t next_epoch_ = 0;
  std::vector<Token> ready_;     // scratch: tokens of the epoch being handled
  Emissions out_scratch_;        // scratch: what the node emits for one epoch
  std::vector<Packet> slots_scratch_;
  std::atomic<bool> has_inbox_{false};
  bool single_lane_ = false;  // exactly one input, wired from one predecessor
  int single_from_port_ = -1;  // single_lane_: the predecessor's port
  std::atomic<bool> busy_{false};
  // Replay with one thread (Runtime::solo_): every chain runs on the calling thread (a nested one
  // too, from a node that waits on TBB work inside process()), so busy_ needs no locked
  // instruction; otherwise claiming and letting go of it pair with park()'s park_seq_ increment.
  bool claim(std::memory_order order);
  void release_busy();
  detail::InputAssembler assembler_;
  std::mutex inbox_mu_;
  std::vector<std::pair<int, Packet>> inbox_;  // feedback packets: (input port, packet)

  // Stats (touched by the thread that holds busy_, or under stats_mu_ for reentrant nodes).
  std::mutex stats_mu_;
  // Written by one thread at a time (the busy_ holder, or under stats_mu_), read by the progress
  // thread too: relaxed loads and stores, as cheap as plain integers.
  std::atomic<std::int64_t> calls_{0}, emitted_{0};
  void add_calls(std::int64_t calls, std::int64_t emitted) {
    calls_.store(calls_.load(std::memory_order_relaxed) + calls, std::memory_order_relaxed);
    emitted_.store(emitted_.load(std::memory_order_relaxed) + emitted, std::memory_order_relaxed);
  }
  std::size_t progress_seen_ = 0;  // latency samples already reported (progress thread only)
  std::vector<std::int64_t> latency_ns_;
  std::size_t max_queue_ = 0;
  std::map<std::string, std::int64_t> counters_;
  std::int64_t degraded_ = 0;
  std::map<std::string, std::int64_t, std::less<>> degraded_reasons_;
  bool degraded_warned_ = false;
  std::vector<TraceEvent> trace_;

  // Tokens one node's handling emits. One is kept: the thread goes on with it in a successor
  // (run_chain), like TBB's task bypass; the others are put to the successors' nodes.
  // Replay (batch): the first is kept and the later ones put at the end in reverse order, so
  // that the thread's LIFO deque hands them to the successor in epoch order and it need not park
  // them. With several threads (bounded), tokens that have waited kHoldLimit while the node works
  // on are put then, so that a slow node's output still pipelines. Live: the last one is kept
  // and the others put at once.
  static constexpr std::chrono::microseconds kHoldLimit{50};
  struct Outbox {
    Outbox(RuntimeNode* n, bool b, bool bd, Token& slot, std::vector<Token>& extra)
        : node(n), batch(b), bounded(bd), held(&slot), more(extra) {}
    RuntimeNode* node;
    bool batch, bounded;
    Token* held;  // the kept token (storage owned by run_chain)
    bool has = false;
    bool timing = false;
    Clock::time_point since;
    // Batch mode only. Owned by run_chain (a per-thread vector that keeps its capacity), so a
    // worker draining several epochs does not allocate per hop; empty between Outboxes.
    std::vector<Token>& more;
    // Where to build the next token (all of its fields are to be set).
    Token& next() {
      if (!has) {
        has = true;
        return *held;
      }
      if (batch) return more.emplace_back();
      node->put(*held);
      return *held;
    }
    // The node is about to handle one more epoch (or call): let go of what has waited enough.
    void flush() {
      if (!has) return;
      if (batch) {
        if (!bounded) return;
        const auto now = Clock::now();
        if (!timing) {
          timing = true;
          since = now;
          return;
        }
        if (now - since < kHoldLimit) return;
        put_more();
        timing = false;
      }
      node->put(*held);
      has = false;
    }
    void put_more() {
      for (auto it = more.rbegin(); it != more.rend(); ++it) node->put(*it);
      more.clear();
    }
    // Puts all but the kept token; false if there is none.
    bool finish() {
      if (!more.empty()) put_more();
      return has;
    }
  };
  void put(const Token& t) {
    for (RuntimeNode* succ : successors_) succ->tbb_->try_put(t);
  }

  void run_chain(const Token& t);
  void on_token(const Token& t, Outbox& box);
  void handle_replay(const Token& t, Outbox& box);
  void park(const Token& t);
  void park_lf(const Token& t);
  void skip_unneeded(std::uint64_t limit);
  void drain_and_release(bool progressed, Outbox& box);
  void drain_and_release_lf(bool progressed, Outbox& box);
  bool epoch_ready();
  bool take_ready_epoch(std::uint64_t& epoch);
  void handle_live(Outbox& box);
  void process_epoch(std::uint64_t epoch, const Token* tokens, std::size_t count, Outbox* box);
  void deliver(const Token& t);
  void drain_inbox_into_assembler();
  // Calls process() for everything the assembler has ready; appends emissions to `out`.
  bool run_assembler(Emissions& out);
  bool call_process(const Packet* slots, Timestamp stamp, Emissions& out);
  void send(std::uint64_t epoch, Emissions& out, Outbox* box);
  void record_call(Clock::time_point start, Timestamp stamp);
};

class Runtime {
 public:
  Runtime(const ValidatedGraph& g, const RunOptions& o) : graph_(g), options_(o) {}
  RunResult run();

  const ValidatedGraph& graph_;
  const RunOptions& options_;
  // The graph's task context, made for what live mode does: the main thread calls wait_for_all()
  // in a loop while the source threads try_put() into the graph. With the default context,
  // wait_for_all() resets the context after every wait and the first try_put() binds it (writing
  // its traits), both racing with the other threads' use of it (ThreadSanitizer on a TSan-built
  // oneTBB, setup.sh test tsan). concurrent_wait makes wait_for_all() leave the context alone
  // (Furrow never cancels it: a failing node aborts through aborting_), fp_settings captures the
  // FPU settings here once instead of at the first submit, and isolated means nothing to bind.
  tbb::task_group_context tbb_context_{
      tbb::task_group_context::isolated,
      tbb::task_group_context::default_traits | tbb::task_group_context::fp_settings |
          tbb::task_group_context::concurrent_wait};
  tbb::flow::graph tbb_graph_{tbb_context_};
  std::vector<std::unique_ptr<RuntimeNode>> nodes_;
  std::vector<int> sources_;  // node indices of sources, graph order
  EpochLog log_;
  bool single_thread_ = false;  // max_allowed_parallelism is 1
  bool solo_ = false;           // replay on one thread: see RuntimeNode::claim
  // The watchdog's clock (coarse, ticked at every 5 ms poll): when a call started, for the
  // "stuck for N s" of a drain timeout, without a clock read per call.
  std::atomic<std::int64_t> now_ns_{0};
  const bool timed_ = options_.collect_stats || !options_.trace_file.empty();
  std::filesystem::path graph_dir_;
  Clock::time_point t0_ = Clock::now();
  bool lockstep_ = false;

  std::atomic<bool> stopping_{false};  // no more injection; in-flight packets still handled
  std::atomic<bool> aborting_{false};  // skip all handling (live error, or drain timeout)
  // Replay: the first epoch (in data order) in which something failed. Epochs before it are
  // still handled to the end, epochs from it on are not: what reaches the sinks before a failure
  // is the same in every run, whatever the thread timing.
  static constexpr std::uint64_t kNoEpoch = detail::kNoEpoch;
  std::atomic<std::uint64_t> fail_epoch_{kNoEpoch};
  bool skip_epoch(std::uint64_t epoch) const {
    return aborting_.load(std::memory_order_relaxed) ||
           epoch >= fail_epoch_.load(std::memory_order_relaxed);
  }
  std::mutex error_mu_;
  Status error_;
  std::uint64_t error_epoch_ = kNoEpoch;
  int error_node_ = -1;
  std::mutex log_mu_;
  std::uint64_t inject_epoch_ = 0;  // replay: the next epoch the scheduler will inject
  // Live back-pressure: per source, the fifo lanes it feeds through fifo edges only.
  struct Watch {
    RuntimeNode* node;
    int port;
    std::size_t capacity;
  };
  std::vector<std::vector<Watch>> backpressure_;

  bool stop_requested() const {
    return stopping_.load(std::memory_order_relaxed) ||
           (options_.stop_flag && options_.stop_flag->load(std::memory_order_relaxed));
  }
  // `epoch`: replay, the epoch the failure belongs to (kNoEpoch: stop handling everything).
  // Of several failures the one of the earliest epoch (then graph order) is reported, so the
  // message does not depend on thread timing either.
  void fail(const RuntimeNode& n, const std::string& what, std::optional<Timestamp> stamp,
            std::uint64_t epoch = kNoEpoch) {
    std::lock_guard<std::mutex> lock(error_mu_);
    const bool replay = options_.mode == RunMode::kReplay && epoch != kNoEpoch;
    if (error_.is_ok() || (replay && (epoch < error_epoch_ ||
                                      (epoch == error_epoch_ && n.index_ < error_node_)))) {
      std::string msg = "node '" + n.node_id() + "' (" + n.node_type() + ")";
      if (stamp) msg += " at packet stamp " + std::to_string(*stamp) + " ns";
      msg += ": " + what;
      error_ = Status::error(msg);
      error_epoch_ = replay ? epoch : kNoEpoch;
      error_node_ = n.index_;
    }
    stopping_ = true;
    if (replay) {
      std::uint64_t cur = fail_epoch_.load();
      while (epoch < cur && !fail_epoch_.compare_exchange_weak(cur, epoch)) {
      }
    } else {
      aborting_ = true;
    }
  }
  void line(const std::string& s) {
    std::lock_guard<std::mutex> lock(log_mu_);
    std::cerr << s << "\n";
  }

 private:
  void build();
  bool open_all();
  void close_all();
  void run_replay();
  void run_live();
  void inject(int source, std::uint64_t epoch, Emissions& batch);  // empties batch
  bool produce(RuntimeNode& s, Emissions& out, bool& eos);
  void source_inbox(RuntimeNode& s);
  void write_trace();
  RunResult collect(double wall_s);
  RunResult progress(double wall_s);
  void abandon(const std::string& why);
  void close_node(RuntimeNode& rn);
};

// ---- RuntimeNode ------------------------------------------------------------------------------

RuntimeNode::RuntimeNode(Runtime& rt, int index, const ValidatedNode& vn)
    : rt_(rt), index_(index), vn_(&vn), contract_(&vn.type->info->contract),
      library_(vn.type->library) {
  is_source_ = contract_->kind == NodeKind::kSource;
}

RunMode RuntimeNode::mode() const { return rt_.options_.mode; }
double RuntimeNode::realtime_factor() const { return rt_.options_.realtime_factor; }
bool RuntimeNode::stop_requested() const { return rt_.stop_requested(); }
const std::filesystem::path& RuntimeNode::graph_dir() const { return rt_.graph_dir_; }
void RuntimeNode::info(const std::string& m) { rt_.line("[" + vn_->id + "] " + m); }
void RuntimeNode::warning(const std::string& m) {
  rt_.line("[" + vn_->id + "] warning: " + m);
  count("warnings", 1);
}
void RuntimeNode::count(const std::string& c, std::int64_t d) {
  std::lock_guard<std::mutex> lock(stats_mu_);
  counters_[c] += d;
}
void RuntimeNode::degraded(std::string_view reason) {
  std::string warn;
  {
    std::lock_guard<std::mutex> lock(stats_mu_);
    ++degraded_;
    auto it = degraded_reasons_.find(reason);
    if (it == degraded_reasons_.end()) it = degraded_reasons_.emplace(std::string(reason), 0).first;
    ++it->second;
    // calls_ counts the calls finished before this one.
    const std::int64_t calls = calls_ + 1;
    const double share = rt_.options_.degraded_warn_share;
    if (!degraded_warned_ && share >= 0.0 && calls >= rt_.options_.degraded_warn_min_calls &&
        static_cast<double>(degraded_) > share * static_cast<double>(calls)) {
      degraded_warned_ = true;
      ++counters_["warnings"];
      char buf[160];
      std::snprintf(buf, sizeof buf, "%lld of the first %lld calls without usable output (",
                    static_cast<long long>(degraded_), static_cast<long long>(calls));
      warn = buf;
      bool first = true;
      for (const auto& [k, v] : degraded_reasons_) {
        warn += (first ? "" : ", ") + k + " " + std::to_string(v);
        first = false;
      }
      std::snprintf(buf, sizeof buf, "), more than %g %%; the end-of-run summary gives the totals",
                    100.0 * share);
      warn += buf;
    }
  }
  if (!warn.empty()) rt_.line("[" + vn_->id + "] warning: " + warn);
}

// The body of this node's function_node. Handles `t`, then goes on in a successor with the token
// this node emitted last, and so on down the graph: one task per chain rather than per hop.
void RuntimeNode::run_chain(const Token& t) {
  const bool batch = rt_.options_.mode == RunMode::kReplay;
  const bool bounded = !rt_.single_thread_;
  RuntimeNode* node = this;
  const Token* cur = &t;
  Token kept[2];  // the token being handled and the one being emitted, alternately
  // Scratch for the Outboxes' extra tokens, one vector per nesting depth on this thread: a node
  // that waits on TBB work inside process() (OpenCV's parallel_for_) may run another chain here.
  // (A deque: growing it keeps the outer depths' vectors where they are.)
  thread_local std::deque<std::vector<Token>> scratch;
  thread_local std::size_t depth = 0;
  while (scratch.size() <= depth) scratch.emplace_back();
  std::vector<Token>& extra = scratch[depth];
  extra.clear();  // a chain that threw may have left tokens here
  ++depth;
  struct Leave {
    ~Leave() { --depth; }
  } leave;
  for (int k = 0;; k ^= 1) {
    Outbox box(node, batch, bounded, kept[k], extra);
    node->on_token(*cur, box);
    const auto& succ = node->successors_;
    // Nothing emitted (parked; a sink never emits, see send()).
    if (!box.finish() || succ.empty()) return;
    for (std::size_t i = 0; i + 1 < succ.size(); ++i) succ[i]->tbb_->try_put(kept[k]);
    node = succ.back();
    cur = &kept[k];
  }
}

void RuntimeNode::on_token(const Token& t, Outbox& box) {
  if (rt_.aborting_.load(std::memory_order_relaxed)) return;
  if (rt_.options_.mode == RunMode::kReplay) {
    handle_replay(t, box);
  } else {
    handle_live(box);  // live: send() already put the packets into our lanes; this is the wake-up
  }
}

void RuntimeNode::deliver(const Token& t) {
  if (t.count == 0) return;
  const std::vector<InEdge>* edges = nullptr;
  for (const auto& [p, list] : in_edges_) {
    if (p == t.from) edges = &list;
  }
  if (!edges) return;
  t.for_each([&](const OutputSet::Emission& e) {
    for (const InEdge& edge : *edges) {
      if (edge.from_port == static_cast<int>(e.port)) {
        assembler_.push(edge.to_port, e.packet);
      }
    }
  });
}

void RuntimeNode::drain_inbox_into_assembler() {
  if (!has_inbox_.load(std::memory_order_acquire)) return;
  has_inbox_.store(false, std::memory_order_relaxed);
  std::vector<std::pair<int, Packet>> box;
  {
    std::lock_guard<std::mutex> lock(inbox_mu_);
    box.swap(inbox_);
  }
  for (auto& [port, p] : box) {
    assembler_.push(port, std::move(p));
  }
}

// Replay: handle complete epochs in epoch order. Whoever holds busy_ does the work; a token that
// finds the node busy is parked in the ring and the worker picks it up. The common case, an idle
// node getting the one token that completes its next epoch, never parks; it takes one lock, or
// none for a node with one predecessor (lock_free_).
void RuntimeNode::handle_replay(const Token& t, Outbox& box) {
  bool fast = false;
  if (claim(std::memory_order_acquire)) {
    if (lock_free_) {
      // busy_ held: next_epoch_ is ours. A token's epoch is published, so is every one before.
      skip_unneeded(t.epoch);
      if (t.epoch == next_epoch_) {  // at most one token per epoch: this one completes it
        ++next_epoch_;
        fast = true;
      } else {
        park_lf(t);
      }
    } else {
      std::lock_guard<tbb::spin_mutex> lock(mu_);
      const std::uint64_t published = rt_.log_.published();
      while (next_epoch_ < t.epoch && next_epoch_ < published &&
             need_[rt_.log_.source(next_epoch_)] == 0) {
        ++next_epoch_;
      }
      if (t.epoch == next_epoch_ && need_[rt_.log_.source(t.epoch)] == 1) {
        ++next_epoch_;
        fast = true;
      } else {
        park(t);
      }
    }
  } else {
    if (lock_free_) {
      park_lf(t);
    } else {
      std::lock_guard<tbb::spin_mutex> lock(mu_);
      park(t);
    }
    // The worker may have let go between its last look and our park: then it is ours.
    if (!claim(std::memory_order_seq_cst)) return;
  }
  if (fast) process_epoch(t.epoch, &t, 1, &box);
  if (lock_free_) drain_and_release_lf(fast, box);
  else drain_and_release(fast, box);
}

bool RuntimeNode::claim(std::memory_order order) {
  if (rt_.solo_) {
    if (busy_.load(std::memory_order_relaxed)) return false;
    busy_.store(true, std::memory_order_relaxed);
    return true;
  }
  return !busy_.exchange(true, order);
}

void RuntimeNode::release_busy() {
  busy_.store(false, rt_.solo_ ? std::memory_order_relaxed : std::memory_order_seq_cst);
}

// Precondition: busy_ held (lock_free_). Advances next_epoch_ over epochs, below `limit` and
// published, whose source does not reach this node.
void RuntimeNode::skip_unneeded(std::uint64_t limit) {
  if (uniform_need_) return;
  limit = std::min(limit, rt_.log_.published());
  while (next_epoch_ < limit && need_[rt_.log_.source(next_epoch_)] == 0) ++next_epoch_;
}

// lock_free_: any thread, busy_ or not. The slot is free: see LfSlot.
void RuntimeNode::park_lf(const Token& t) {
  LfSlot& slot = lf_ring_[t.epoch & lf_mask_];
  slot.token = t;
  slot.full.store(true, std::memory_order_release);
  std::uint64_t end = lf_end_.load(std::memory_order_relaxed);
  while (end < t.epoch + 1 &&
         !lf_end_.compare_exchange_weak(end, t.epoch + 1, std::memory_order_relaxed)) {
  }
  park_seq_.fetch_add(1, std::memory_order_seq_cst);  // pairs with drain_and_release_lf()
}

// Precondition: busy_ held (lock_free_). Like drain_and_release, without mu_: the parked tokens
// are the ones in full slots; park_seq_ - taken_ of them.
void RuntimeNode::drain_and_release_lf(bool progressed, Outbox& box) {
  for (;;) {
    std::uint64_t seen = park_seq_.load(std::memory_order_acquire);
    if (seen != drained_seq_ || (progressed && seen != taken_)) {
      for (;;) {
        skip_unneeded(UINT64_MAX);
        LfSlot& slot = lf_ring_[next_epoch_ & lf_mask_];
        if (!slot.full.load(std::memory_order_acquire) || slot.token.epoch != next_epoch_) break;
        max_queue_ = std::max<std::size_t>(
            max_queue_, lf_end_.load(std::memory_order_relaxed) - next_epoch_);
        const Token t = std::move(slot.token);
        slot.token = Token();
        slot.full.store(false, std::memory_order_release);
        ++taken_;
        const std::uint64_t epoch = next_epoch_++;
        box.flush();
        process_epoch(epoch, &t, 1, &box);
        seen = park_seq_.load(std::memory_order_acquire);
      }
      drained_seq_ = seen;
    }
    const std::uint64_t drained = drained_seq_;
    release_busy();
    // A token parked after our last look saw busy_ set and left it to us.
    if (park_seq_.load(std::memory_order_seq_cst) == drained) return;
    if (!claim(std::memory_order_acquire)) return;
    progressed = false;
  }
}

// Precondition: mu_ held.
void RuntimeNode::park(const Token& t) {
  ensure_ring(t.epoch);
  Slot& slot = slot_of(t.epoch);
  if (slot.count++ == 0) slot.first = t;
  else slot.rest.push_back(t);
  ring_end_ = std::max(ring_end_, t.epoch + 1);
  max_queue_ = std::max<std::size_t>(max_queue_, ring_end_ - next_epoch_);
  parked_.fetch_add(1, std::memory_order_relaxed);
  park_seq_.fetch_add(1, std::memory_order_seq_cst);  // pairs with drain_and_release()
}

// Precondition: busy_ held. Handles every complete parked epoch, then lets go of busy_.
// `progressed`: the caller just advanced next_epoch_, which may have made parked epochs ready.
void RuntimeNode::drain_and_release(bool progressed, Outbox& box) {
  for (;;) {
    std::uint64_t seen = park_seq_.load(std::memory_order_acquire);
    if (seen != drained_seq_ || (progressed && parked_.load(std::memory_order_relaxed) > 0)) {
      std::unique_lock<tbb::spin_mutex> lock(mu_);
      seen = park_seq_.load(std::memory_order_relaxed);
      std::uint64_t epoch = 0;
      while (take_ready_epoch(epoch)) {
        lock.unlock();
        box.flush();
        process_epoch(epoch, ready_.data(), ready_.size(), &box);
        lock.lock();
        seen = park_seq_.load(std::memory_order_relaxed);
      }
      drained_seq_ = seen;
    }
    const std::uint64_t drained = drained_seq_;
    release_busy();
    // A token parked after our last look saw busy_ set and left it to us.
    if (park_seq_.load(std::memory_order_seq_cst) == drained) return;
    if (!claim(std::memory_order_acquire)) return;
    progressed = false;
  }
}

// Precondition: mu_ held. Skips epochs whose source does not reach this node.
bool RuntimeNode::epoch_ready() {
  const std::uint64_t published = rt_.log_.published();
  while (next_epoch_ < published) {
    const int need = need_[rt_.log_.source(next_epoch_)];
    if (need != 0) return !ring_.empty() && slot_of(next_epoch_).count >= need;
    ++next_epoch_;  // no token ever comes for this epoch: its slot stayed empty
  }
  return false;
}

// Precondition: mu_ held. Moves the next complete epoch's tokens into ready_.
bool RuntimeNode::take_ready_epoch(std::uint64_t& epoch) {
  if (!epoch_ready()) return false;
  Slot& slot = slot_of(next_epoch_);
  parked_.fetch_sub(slot.count, std::memory_order_relaxed);
  ready_.clear();
  ready_.push_back(std::move(slot.first));
  for (auto& t : slot.rest) ready_.push_back(std::move(t));
  slot.rest.clear();
  slot.first = Token();
  slot.count = 0;
  if (ready_.size() > 1) {
    std::sort(ready_.begin(), ready_.end(),
              [](const Token& a, const Token& b) { return a.from < b.from; });
  }
  epoch = next_epoch_++;
  return true;
}

void RuntimeNode::process_epoch(std::uint64_t epoch, const Token* tokens, std::size_t count,
                                Outbox* box) {
  if (rt_.skip_epoch(epoch)) return;
  current_epoch_ = epoch;
  out_scratch_.clear();
  if (single_lane_ && count == 1 && !has_inbox_.load(std::memory_order_acquire)) {
    // One input wired from one predecessor: no ordering to do, skip the queues.
    const Token& t = tokens[0];
    const int from_port = single_from_port_;
    bool ok = true;
    t.for_each([&](const OutputSet::Emission& e) {
      if (ok && static_cast<int>(e.port) == from_port) {
        ok = call_process(&e.packet, e.packet.stamp(), out_scratch_);
      }
    });
    if (!ok) return;
  } else {
    // Deterministic order inside an epoch: feedback from earlier epochs first, then
    // predecessors in graph order (take_ready_epoch sorted them), each in emission order.
    drain_inbox_into_assembler();
    for (std::size_t i = 0; i < count; ++i) deliver(tokens[i]);
    if (!run_assembler(out_scratch_)) return;
  }
  send(epoch, out_scratch_, box);
}

void RuntimeNode::handle_live(Outbox& box) {
  const bool reentrant = contract_->concurrency == Concurrency::kReentrant;
  for (;;) {
    if (!reentrant && busy_.exchange(true, std::memory_order_acquire)) return;
    for (;;) {
      if (rt_.aborting_.load(std::memory_order_relaxed)) break;
      std::vector<Packet> slots;
      Timestamp stamp = 0;
      std::uint64_t ticket = 0;
      {
        std::lock_guard<tbb::spin_mutex> lock(mu_);
        drain_inbox_into_assembler();
        if (!assembler_.pop(slots, stamp)) break;
        publish_depth();
        ticket = next_ticket_++;
      }
      Emissions out;
      const bool ok = call_process(slots.data(), stamp, out);
      if (!reentrant) {
        if (!ok) break;
        box.flush();
        send(0, out, &box);
        continue;
      }
      // Reentrant: send in ticket order. Whoever completes the oldest outstanding ticket sends
      // it and every later one already done (a failed call sends nothing but keeps the order).
      std::lock_guard<std::mutex> lock(reorder_mu_);
      reorder_.emplace(ticket, ok ? std::move(out) : Emissions());
      while (!reorder_.empty() && reorder_.begin()->first == next_send_) {
        Emissions ready = std::move(reorder_.begin()->second);
        reorder_.erase(reorder_.begin());
        ++next_send_;
        box.flush();
        send(0, ready, &box);
      }
      if (!ok) break;
    }
    if (reentrant) return;
    busy_.store(false, std::memory_order_release);
    std::lock_guard<tbb::spin_mutex> lock(mu_);
    if (assembler_.depth() == 0 || rt_.aborting_.load(std::memory_order_relaxed)) return;
  }
}

bool RuntimeNode::run_assembler(Emissions& out) {
  Timestamp stamp = 0;
  while (assembler_.pop(slots_scratch_, stamp)) {
    if (!call_process(slots_scratch_.data(), stamp, out)) return false;
  }
  return true;
}

void RuntimeNode::record_call(Clock::time_point start, Timestamp stamp) {
  if (!rt_.options_.collect_stats && rt_.options_.trace_file.empty()) return;
  const auto end = Clock::now();
  const std::int64_t dur = std::chrono::duration_cast<std::chrono::nanoseconds>(end - start).count();
  std::lock_guard<std::mutex> lock(stats_mu_);
  if (rt_.options_.collect_stats && latency_ns_.size() < (1u << 22)) latency_ns_.push_back(dur);
  if (!rt_.options_.trace_file.empty() && trace_.size() < (1u << 22)) {
    const std::int64_t s =
        std::chrono::duration_cast<std::chrono::nanoseconds>(start - rt_.t0_).count();
    trace_.push_back({index_, s, dur, stamp,
                      static_cast<unsigned>(std::hash<std::thread::id>{}(std::this_thread::get_id()) % 1000)});
  }
}

// enter() and abandon() are a Dekker pair: enter publishes active_ then reads closed_, abandon
// publishes closed_ then reads active_. A serial node is entered by one thread at a time (the
// busy_ holder, a source's thread, open/close), so its count needs no locked instruction; and with
// membarrier(2) the fence that makes the pair work is paid by abandon() (a system call, once per
// stuck run) instead of by every call (light_fence is then only a compiler barrier).
bool RuntimeNode::enter(const char* what, Timestamp stamp) {
  if (contract_->concurrency == Concurrency::kReentrant) {
    active_.fetch_add(1, std::memory_order_seq_cst);
  } else {
    active_.store(active_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    light_fence();
  }
  if (closed_.load(std::memory_order_seq_cst)) {
    leave();
    return false;
  }
  active_stamp_.store(stamp, std::memory_order_relaxed);
  active_what_.store(what, std::memory_order_relaxed);
  active_since_ns_.store(rt_.now_ns_.load(std::memory_order_relaxed), std::memory_order_relaxed);
  return true;
}

void RuntimeNode::leave() {
  if (contract_->concurrency == Concurrency::kReentrant) {
    active_.fetch_sub(1, std::memory_order_seq_cst);
  } else {
    active_.store(active_.load(std::memory_order_relaxed) - 1, std::memory_order_release);
  }
}

bool RuntimeNode::call_process(const Packet* slots, Timestamp stamp, Emissions& out) {
  const bool timed = rt_.timed_;
  if (!enter("process()", stamp)) return false;
  const auto start = timed ? Clock::now() : Clock::time_point();
  const std::size_t before = out.size();
  Status st;
  {
    detail::CrashScope scope(vn_->id.c_str(), contract_->type_name.c_str(), "process()", stamp);
    try {
      InputSet in(*contract_, slots, stamp);
      OutputSet os(*contract_, out);
      st = node_->process(in, os);
    } catch (const std::exception& e) {
      st = Status::error(std::string("threw: ") + e.what());
    } catch (...) {
      st = Status::error("threw an exception that is not a std::exception");
    }
  }
  leave();
  if (timed) record_call(start, stamp);
  if (contract_->concurrency == Concurrency::kReentrant) {
    std::lock_guard<std::mutex> lock(stats_mu_);
    add_calls(1, static_cast<std::int64_t>(out.size() - before));
  } else {
    add_calls(1, static_cast<std::int64_t>(out.size() - before));
  }
  const std::uint64_t epoch = mode() == RunMode::kReplay ? current_epoch_ : Runtime::kNoEpoch;
  if (st.is_error()) {
    rt_.fail(*this, st.message(), stamp, epoch);
    return false;
  }
  if (st.is_end_of_stream()) {
    rt_.fail(*this, "process() returned end_of_stream, which only sources may return", stamp, epoch);
    return false;
  }
  return true;
}

void RuntimeNode::send(std::uint64_t epoch, Emissions& out, Outbox* box) {
  // Feedback edges bypass the flow graph: their packets wait in the target's inbox for its next
  // epoch (replay runs in lockstep when a graph has feedback, so that is deterministic).
  if (!feedback_out_.empty() && !out.empty()) {
    for (const auto& [target, edge] : feedback_out_) {
      RuntimeNode& t = *rt_.nodes_[target];
      std::lock_guard<std::mutex> lock(t.inbox_mu_);
      for (const auto& e : out) {
        if (static_cast<int>(e.port) == edge.from_port) t.inbox_.emplace_back(edge.to_port, e.packet);
      }
      t.has_inbox_.store(true, std::memory_order_release);
    }
  }
  // Nobody downstream (a sink); in live mode a token without packets tells nobody anything.
  if (successors_.empty() || (rt_.options_.mode == RunMode::kLive && out.empty())) {
    out.clear();
    return;
  }
  // Built in place: in the token the thread goes on with (run_chain), or the scheduler's.
  Token local;
  Token& t = box ? box->next() : local;
  t.epoch = epoch;
  t.from = index_;
  t.count = static_cast<std::uint32_t>(out.size());
  if (out.size() == 1) {
    t.one = std::move(out.front());
    t.many.reset();
  } else {
    t.one.packet = Packet();
    if (out.empty()) t.many.reset();
    else t.many = std::make_shared<const Emissions>(std::move(out));
  }
  out.clear();
  if (rt_.options_.mode == RunMode::kLive) {
    // Live: packets go straight into each successor's lanes, where queue policies apply and
    // depth is visible to back-pressure at once; the flow graph only carries a wake-up.
    for (RuntimeNode* succ : successors_) {
      std::lock_guard<tbb::spin_mutex> lock(succ->mu_);
      succ->deliver(t);
      succ->publish_depth();
    }
    t.count = 0;
    t.one.packet = Packet();
    t.many.reset();
  }
  if (!box) source_out_->try_put(t);
}

// ---- Runtime ----------------------------------------------------------------------------------

void Runtime::build() {
  graph_dir_ = graph_.spec.file.empty() ? std::filesystem::current_path()
                                        : std::filesystem::absolute(graph_.spec.file).parent_path();
  const std::size_t n = graph_.nodes.size();
  for (std::size_t i = 0; i < n; ++i) {
    nodes_.push_back(std::make_unique<RuntimeNode>(*this, static_cast<int>(i), graph_.nodes[i]));
    if (nodes_.back()->is_source_) sources_.push_back(static_cast<int>(i));
  }
  // Forward edges leaving each node (indices into graph_.edges): every walk below is linear.
  std::vector<std::vector<std::size_t>> out_edges(n);
  for (std::size_t k = 0; k < graph_.edges.size(); ++k) {
    if (!graph_.edges[k].feedback) out_edges[graph_.edges[k].from].push_back(k);
  }
  // Which sources reach which nodes (forward edges only), to know how many tokens an epoch brings.
  std::vector<std::vector<bool>> reach(n, std::vector<bool>(sources_.size(), false));
  for (std::size_t s = 0; s < sources_.size(); ++s) reach[sources_[s]][s] = true;
  for (int u : graph_.topo_order) {
    for (std::size_t k : out_edges[u]) {
      const int v = graph_.edges[k].to;
      for (std::size_t s = 0; s < sources_.size(); ++s) {
        if (reach[u][s]) reach[v][s] = true;
      }
    }
  }
  // Live back-pressure: a source waits only for the fifo lanes it feeds through fifo edges. A
  // `latest` edge drops instead of waiting, so nothing behind it holds the source back, and a
  // lane fed by another source's branch never does.
  backpressure_.assign(sources_.size(), {});
  if (options_.mode == RunMode::kLive) {
    for (std::size_t s = 0; s < sources_.size(); ++s) {
      std::vector<bool> seen(n, false);
      std::vector<int> stack{sources_[s]};
      seen[sources_[s]] = true;
      while (!stack.empty()) {
        const int u = stack.back();
        stack.pop_back();
        for (std::size_t k : out_edges[u]) {
          const ValidatedEdge& e = graph_.edges[k];
          if (e.queue != QueuePolicy::kFifo) continue;
          backpressure_[s].push_back({nodes_[e.to].get(), e.to_port, e.capacity});
          if (!seen[e.to]) {
            seen[e.to] = true;
            stack.push_back(e.to);
          }
        }
      }
    }
  }
  for (auto& node : nodes_) node->need_.assign(sources_.size(), 0);
  for (const auto& e : graph_.edges) {
    RuntimeNode& dst = *nodes_[e.to];
    if (e.feedback) {
      nodes_[e.from]->feedback_out_.push_back({e.to, {e.from_port, e.to_port}});
      lockstep_ = true;
      continue;
    }
    auto& list = dst.edges_from(e.from);
    if (list.empty()) {
      for (std::size_t s = 0; s < sources_.size(); ++s) {
        if (reach[e.from][s]) ++dst.need_[s];
      }
    }
    list.push_back({e.from_port, e.to_port});
  }
  // Live: each input lane's queue policy.
  std::vector<std::vector<detail::InputAssembler::Lane>> lanes(n);
  for (std::size_t i = 0; i < n; ++i) lanes[i].resize(graph_.nodes[i].type->info->contract.inputs.size());
  if (options_.mode == RunMode::kLive) {
    for (const auto& e : graph_.edges) lanes[e.to][e.to_port] = {e.queue, e.capacity};
  }
  // Replay: at most this many epochs are in flight (see run_replay).
  const std::size_t window = lockstep_ ? 1 : std::max<std::size_t>(options_.replay_window, 1);
  for (std::size_t i = 0; i < n; ++i) {
    RuntimeNode& rn = *nodes_[i];
    const std::size_t inputs = rn.contract_->inputs.size();
    rn.lane_depth_ = std::make_unique<std::atomic<std::size_t>[]>(inputs);
    for (std::size_t p = 0; p < inputs; ++p) rn.lane_depth_[p].store(0);
    rn.assembler_ = detail::InputAssembler(inputs, graph_.nodes[i].input_policy, lanes[i]);
    rn.single_lane_ = inputs == 1 && rn.in_edges_.size() == 1 && rn.in_edges_[0].second.size() == 1;
    if (rn.single_lane_) rn.single_from_port_ = rn.in_edges_[0].second[0].from_port;
    if (options_.mode == RunMode::kReplay && !rn.is_source_ && window <= 4096 &&
        std::all_of(rn.need_.begin(), rn.need_.end(), [](int k) { return k <= 1; })) {
      rn.lock_free_ = true;
      rn.uniform_need_ = !rn.need_.empty() &&
                         std::all_of(rn.need_.begin(), rn.need_.end(), [](int k) { return k == 1; });
      std::size_t size = 1;
      while (size < window) size *= 2;
      rn.lf_ring_ = std::make_unique<RuntimeNode::LfSlot[]>(size);
      rn.lf_mask_ = size - 1;
    }
    rn.slots_scratch_.assign(inputs, Packet());
    if (rn.is_source_) {
      rn.source_out_ = std::make_unique<tbb::flow::broadcast_node<Token>>(tbb_graph_);
    } else {
      RuntimeNode* self = &rn;
      rn.tbb_ = std::make_unique<RuntimeNode::Tbb>(
          tbb_graph_, tbb::flow::unlimited,
          [self](const Token& t) {
            self->run_chain(t);
            return tbb::flow::continue_msg();
          });
    }
  }
  std::set<std::pair<int, int>> linked;
  for (const auto& e : graph_.edges) {
    if (e.feedback) continue;
    // One successor per (predecessor, successor) pair; ports are resolved from the token. Only
    // sources have TBB edges: other nodes put their tokens themselves (RuntimeNode::Outbox).
    if (!linked.insert({e.from, e.to}).second) continue;
    RuntimeNode& src = *nodes_[e.from];
    src.successors_.push_back(nodes_[e.to].get());
    if (src.source_out_) tbb::flow::make_edge(*src.source_out_, *nodes_[e.to]->tbb_);
  }
  for (const auto& s : sources_) {
    if (!graph_.nodes[s].type->info->contract.inputs.empty()) lockstep_ = true;
  }
}

bool Runtime::open_all() {
  for (int i : graph_.topo_order) {
    RuntimeNode& rn = *nodes_[i];
    const char* id = rn.vn_->id.c_str();
    const char* type = rn.contract_->type_name.c_str();
    try {
      detail::CrashScope scope(id, type, "its constructor", detail::kNoStamp);
      rn.node_ = rn.vn_->type->info->create(rn.vn_->params.get());
    } catch (const std::exception& e) {
      fail(rn, std::string("cannot be created: ") + e.what(), std::nullopt);
      return false;
    } catch (...) {
      fail(rn, "cannot be created: the constructor threw an exception that is not a "
               "std::exception", std::nullopt);
      return false;
    }
    Status st;
    rn.enter("open()", 0);
    try {
      detail::CrashScope scope(id, type, "open()", detail::kNoStamp);
      st = rn.node_->open(rn);
    } catch (const std::exception& e) {
      st = Status::error(std::string("open() threw: ") + e.what());
    } catch (...) {
      st = Status::error("open() threw an exception that is not a std::exception");
    }
    rn.leave();
    if (!st.is_ok()) {
      fail(rn, "open failed: " + st.message(), std::nullopt);
      return false;
    }
    rn.opened_ = true;
  }
  return true;
}

void Runtime::close_node(RuntimeNode& rn) {
  if (!rn.opened_ || rn.close_claimed_.exchange(true)) return;
  Status st;
  try {
    detail::CrashScope scope(rn.vn_->id.c_str(), rn.contract_->type_name.c_str(), "close()",
                             detail::kNoStamp);
    st = rn.node_->close(rn);
  } catch (const std::exception& e) {
    st = Status::error(std::string("close() threw: ") + e.what());
  } catch (...) {
    st = Status::error("close() threw an exception that is not a std::exception");
  }
  if (st.is_error()) {
    std::lock_guard<std::mutex> lock(error_mu_);
    if (error_.is_ok()) {
      error_ = Status::error("node '" + rn.node_id() + "' (" + rn.node_type() +
                             "): close failed: " + st.message());
    } else {
      line("[" + rn.node_id() + "] close failed too: " + st.message());
    }
  }
}

void Runtime::close_all() {
  // Every opened node is closed, in topological order (nothing flows any more).
  for (int i : graph_.topo_order) close_node(*nodes_[i]);
}

bool Runtime::produce(RuntimeNode& s, Emissions& out, bool& eos) {
  eos = false;
  const bool timed = options_.collect_stats || !options_.trace_file.empty();
  const auto start = timed ? Clock::now() : Clock::time_point();
  Status st;
  if (!s.enter("produce()", 0)) return false;
  try {
    detail::CrashScope scope(s.vn_->id.c_str(), s.contract_->type_name.c_str(), "produce()",
                             detail::kNoStamp);
    OutputSet os(*s.contract_, out);
    st = s.node_->produce(os);
  } catch (const std::exception& e) {
    st = Status::error(std::string("threw: ") + e.what());
  } catch (...) {
    st = Status::error("threw an exception that is not a std::exception");
  }
  s.leave();
  s.add_calls(1, static_cast<std::int64_t>(out.size()));
  if (timed) s.record_call(start, out.empty() ? 0 : out.front().packet.stamp());
  if (st.is_end_of_stream()) {
    eos = true;
    return true;
  }
  if (st.is_error()) {
    // Replay: the batch would have been the next epoch; everything injected before it is handled.
    fail(s, st.message(), out.empty() ? std::nullopt : std::optional<Timestamp>(out.front().packet.stamp()),
         options_.mode == RunMode::kReplay ? inject_epoch_ : kNoEpoch);
    return false;
  }
  return true;
}

void Runtime::source_inbox(RuntimeNode& s) {
  std::vector<std::pair<int, Packet>> box;
  {
    std::lock_guard<std::mutex> lock(s.inbox_mu_);
    box.swap(s.inbox_);
  }
  for (auto& [port, p] : box) s.assembler_.push(port, std::move(p));
  s.current_epoch_ = inject_epoch_;
  Emissions ignored;
  s.run_assembler(ignored);
  if (!ignored.empty()) fail(s, "a source may only emit from produce(), not process()", std::nullopt);
}

void Runtime::inject(int source, std::uint64_t epoch, Emissions& batch) {
  RuntimeNode& s = *nodes_[source];
  s.send(epoch, batch, nullptr);
}

void Runtime::run_replay() {
  struct Pending {
    Emissions batch;
    bool has = false, done = false;
    Timestamp stamp = 0;
  };
  std::vector<Pending> pend(sources_.size());
  std::uint64_t epoch = 0;
  std::size_t since_wait = 0;
  auto refill = [&](std::size_t k) {
    RuntimeNode& s = *nodes_[sources_[k]];
    if (!s.contract_->inputs.empty()) source_inbox(s);
    Emissions& out = pend[k].batch;  // reused: no allocation per batch
    for (std::size_t tries = 0; tries < 1000000; ++tries) {
      if (aborting_ || stop_requested()) return;
      out.clear();
      bool eos = false;
      if (!produce(s, out, eos)) return;
      if (eos) {
        out.clear();
        pend[k].done = true;
        return;
      }
      if (out.empty()) continue;
      Timestamp t = out.front().packet.stamp();
      for (const auto& e : out) t = std::min(t, e.packet.stamp());
      pend[k].has = true;
      pend[k].done = false;
      pend[k].stamp = t;
      return;
    }
    fail(s, "produce() emitted nothing a million times in a row without ending", std::nullopt);
  };
  for (std::size_t k = 0; k < sources_.size(); ++k) refill(k);
  while (!aborting_ && !stop_requested()) {
    int best = -1;
    for (std::size_t k = 0; k < sources_.size(); ++k) {
      if (pend[k].has && (best < 0 || pend[k].stamp < pend[best].stamp)) best = static_cast<int>(k);
    }
    if (best < 0) break;
    log_.append(epoch, best);
    pend[best].has = false;
    inject(sources_[best], epoch, pend[best].batch);
    inject_epoch_ = ++epoch;
    if (lockstep_ || ++since_wait >= options_.replay_window) {
      tbb_graph_.wait_for_all();
      since_wait = 0;
    }
    refill(static_cast<std::size_t>(best));
  }
  tbb_graph_.wait_for_all();
}

void Runtime::run_live() {
  std::atomic<std::uint64_t> epoch{0};
  std::atomic<int> running{static_cast<int>(sources_.size())};
  std::vector<std::thread> threads;
  // A source waits while any fifo lane downstream of it (backpressure_) is full.
  auto downstream_full = [&](std::size_t k) {
    for (const Watch& w : backpressure_[k]) {
      if (w.node->lane_depth_[w.port].load(std::memory_order_relaxed) >= w.capacity) return true;
    }
    return false;
  };
  for (std::size_t k = 0; k < sources_.size(); ++k) {
    threads.emplace_back([&, k] {
      RuntimeNode& s = *nodes_[sources_[k]];
      while (!aborting_ && !stop_requested()) {
        if (!s.contract_->inputs.empty()) source_inbox(s);
        Emissions out;
        bool eos = false;
        if (!produce(s, out, eos) || eos) break;
        if (out.empty()) continue;
        while (downstream_full(k) && !aborting_ && !stop_requested()) {
          std::this_thread::sleep_for(std::chrono::microseconds(100));
        }
        inject(s.index_, epoch++, out);
      }
      --running;
    });
  }
  while (running.load() > 0) {
    tbb_graph_.wait_for_all();
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  for (auto& t : threads) t.join();
  tbb_graph_.wait_for_all();
}

RunResult Runtime::run() {
  const auto wall0 = Clock::now();
  detail::run_started();
  struct Ended {
    ~Ended() { detail::run_ended(); }
  } ended;
  std::unique_ptr<tbb::global_control> control;
  if (options_.threads > 0) {
    control = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                    static_cast<std::size_t>(options_.threads));
  }
  single_thread_ = tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism) == 1;
  solo_ = single_thread_ && options_.mode == RunMode::kReplay;
  build();
  // After a stop (a signal, or a failure) in-flight work gets drain_timeout_s; then handling is
  // abandoned (aborting_). A node still inside a call a moment later is stuck: abandon() reports
  // it, closes every node that can be closed and ends the process (options_.on_stuck). The
  // watchdog polls the stop flags (set from a signal handler) every 5 ms, and is woken at once
  // when the run ends. run_graph does not wait for it to go either: on a busy machine a thread
  // that was just woken may get a core only after the scheduler's next round, several ms later
  // (a fifth of a 20 ms benchmark run). Once `finished` is set it touches nothing of this
  // Runtime, only the shared state it holds; it is joined instead if it is inside abandon().
  struct Finish {
    std::mutex mu;
    std::condition_variable cv;
    bool finished = false;
    bool abandoning = false;
  };
  const auto fin = std::make_shared<Finish>();
  std::mutex& finished_mu = fin->mu;
  std::condition_variable& finished_cv = fin->cv;
  bool& finished = fin->finished;
  now_ns_.store(coarse_now_ns(), std::memory_order_relaxed);
  std::thread watchdog([this, fin] {
    std::unique_lock<std::mutex> lock(fin->mu);
    bool& finished = fin->finished;
    auto forced = [&] { return options_.force_stop_flag && options_.force_stop_flag->load(); };
    auto seconds = [](double s) {
      return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
    };
    // Waits one poll period; false once the run finished (then nothing of `this` is touched).
    auto poll = [&] {
      fin->cv.wait_for(lock, std::chrono::milliseconds(5), [&] { return finished; });
      if (finished) return false;
      now_ns_.store(coarse_now_ns(), std::memory_order_relaxed);
      return true;
    };
    while (!finished && !stop_requested() && !forced()) {
      if (!poll()) return;
    }
    if (finished) return;
    const auto deadline = Clock::now() + seconds(options_.drain_timeout_s);
    while (!forced() && Clock::now() < deadline) {
      if (!poll()) return;
    }
    const bool by_force = forced();
    aborting_ = true;
    // Abandoned handling ends within a moment unless a node is inside a call that does not
    // return.
    const auto grace = Clock::now() + seconds(std::min(1.0, std::max(0.1, options_.drain_timeout_s)));
    while (Clock::now() < grace) {
      if (!poll()) return;
    }
    fin->abandoning = true;  // run() joins this thread now
    lock.unlock();
    char buf[96];
    std::snprintf(buf, sizeof buf, "%.1f s", options_.drain_timeout_s);
    abandon(by_force ? std::string("the run was stopped a second time")
                     : std::string("draining did not finish within ") + buf);
  });
  std::thread progress_thread;
  if (options_.on_progress) {
    progress_thread = std::thread([&] {
      std::unique_lock<std::mutex> lock(finished_mu);
      const auto period = std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double>(std::max(options_.progress_interval_s, 0.01)));
      while (!finished_cv.wait_for(lock, period, [&] { return finished; })) {
        lock.unlock();
        options_.on_progress(progress(std::chrono::duration<double>(Clock::now() - wall0).count()));
        lock.lock();
      }
    });
  }
  if (open_all()) {
    if (options_.mode == RunMode::kReplay) run_replay();
    else run_live();
  }
  tbb_graph_.wait_for_all();
  bool join_watchdog = false;
  {
    std::lock_guard<std::mutex> lock(finished_mu);
    finished = true;
    join_watchdog = fin->abandoning;
  }
  finished_cv.notify_all();
  if (join_watchdog) watchdog.join();
  else watchdog.detach();
  if (progress_thread.joinable()) progress_thread.join();
  close_all();
  const double wall = std::chrono::duration<double>(Clock::now() - wall0).count();
  if (!options_.trace_file.empty()) write_trace();
  return collect(wall);
}

// The drain timeout expired with nodes still inside a call (a blocked read, an endless loop):
// the run cannot return, since those threads cannot be taken back. Says which nodes are stuck,
// closes every node that is not (sinks flush, devices go to their safe state), writes out what
// output files still buffer, and hands over to options_.on_stuck (default: exit status 1).
void Runtime::abandon(const std::string& why) {
  const std::int64_t now = coarse_now_ns();
  std::string stuck;
  for (auto& n : nodes_) {
    n->closed_.store(true, std::memory_order_seq_cst);  // no call starts any more
  }
  heavy_fence();  // pairs with RuntimeNode::enter's light_fence
  for (auto& n : nodes_) {
    if (n->active_.load(std::memory_order_seq_cst) == 0) continue;
    const Timestamp stamp = n->active_stamp_.load();
    const double for_s = (now - n->active_since_ns_.load()) / 1e9;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.1f", for_s);
    stuck += "\n  node '" + n->node_id() + "' (" + n->node_type() + ") stuck in " +
             n->active_what_.load() +
             (std::string(n->active_what_.load()) == "process()"
                  ? " at packet stamp " + std::to_string(stamp) + " ns"
                  : std::string()) +
             " for " + buf + " s";
  }
  if (stuck.empty()) stuck = "\n  (no node is inside a call: the runtime itself did not finish)";
  {
    std::lock_guard<std::mutex> lock(error_mu_);
    const std::string earlier = error_.is_ok() ? "" : "\n  earlier error: " + error_.message();
    error_ = Status::error(why + "; abandoned the run:" + stuck + earlier);
  }
  for (int i : graph_.topo_order) {
    RuntimeNode& rn = *nodes_[i];
    if (rn.active_.load(std::memory_order_seq_cst) == 0) close_node(rn);
  }
  detail::flush_outputs_now();
  RunResult r;
  r.status = error_;
  r.stopped_by_signal = options_.stop_flag && options_.stop_flag->load();
  r.abandoned = true;
  for (const auto& n : nodes_) {
    NodeStats st;
    st.id = n->node_id();
    st.type = n->node_type();
    r.nodes.push_back(std::move(st));
  }
  if (options_.on_stuck) options_.on_stuck(r);
  std::fprintf(stderr, "furrow: run failed: %s\n", r.status.message().c_str());
  std::fflush(stderr);
  std::_Exit(1);
}

void Runtime::write_trace() {
  std::ofstream f(options_.trace_file);
  if (!f) {
    line("warning: cannot write trace file " + options_.trace_file);
    return;
  }
  // One event per line, as before; nlohmann escapes names and has no fixed-size buffer (the
  // snprintf this replaces cut events with long node ids into invalid JSON).
  using Json = nlohmann::ordered_json;
  f << "{\"displayTimeUnit\":\"ms\",\"traceEvents\":[\n";
  bool first = true;
  for (const auto& n : nodes_) {
    const Json e = {{"name", "thread_name"},
                    {"ph", "M"},
                    {"pid", 1},
                    {"tid", n->index_ + 1},
                    {"args", {{"name", n->node_id() + " (" + n->node_type() + ")"}}}};
    f << (first ? "" : ",\n") << e.dump();
    first = false;
  }
  for (const auto& n : nodes_) {
    for (const auto& t : n->trace_) {
      const Json e = {{"name", n->node_id()},
                      {"cat", n->node_type()},
                      {"ph", "X"},
                      {"pid", 1},
                      {"tid", n->index_ + 1},
                      {"ts", static_cast<double>(t.start_ns) / 1e3},
                      {"dur", static_cast<double>(t.dur_ns) / 1e3},
                      {"args", {{"stamp_ns", static_cast<long long>(t.stamp)}}}};
      f << ",\n" << e.dump();
    }
  }
  f << "\n]}\n";
}

RunResult Runtime::progress(double wall_s) {
  RunResult r;
  r.wall_s = wall_s;
  for (const auto& n : nodes_) {
    NodeStats s;
    s.id = n->node_id();
    s.type = n->node_type();
    s.calls = n->calls_.load(std::memory_order_relaxed);
    s.emitted = n->emitted_.load(std::memory_order_relaxed);
    std::vector<std::int64_t> lat;
    {
      std::lock_guard<std::mutex> lock(n->stats_mu_);
      s.counters = n->counters_;
      if (n->progress_seen_ < n->latency_ns_.size()) {
        lat.assign(n->latency_ns_.begin() + static_cast<std::ptrdiff_t>(n->progress_seen_),
                   n->latency_ns_.end());
        n->progress_seen_ = n->latency_ns_.size();
      }
    }
    if (!lat.empty()) {
      std::sort(lat.begin(), lat.end());
      auto pct = [&](double q) {
        return lat[std::min(lat.size() - 1, static_cast<std::size_t>(q * (lat.size() - 1) + 0.5))] / 1e3;
      };
      s.p50_us = pct(0.5);
      s.p99_us = pct(0.99);
      s.max_us = lat.back() / 1e3;
    }
    r.nodes.push_back(std::move(s));
  }
  return r;
}

RunResult Runtime::collect(double wall_s) {
  RunResult r;
  r.status = error_;
  r.wall_s = wall_s;
  r.stopped_by_signal = options_.stop_flag && options_.stop_flag->load();
  for (const auto& n : nodes_) {
    NodeStats s;
    s.id = n->node_id();
    s.type = n->node_type();
    s.calls = n->calls_.load(std::memory_order_relaxed);
    s.emitted = n->emitted_.load(std::memory_order_relaxed);
    s.max_queue = n->max_queue_;
    s.dropped = static_cast<std::int64_t>(n->assembler_.dropped());
    s.counters = n->counters_;
    s.degraded = n->degraded_;
    s.degraded_reasons.insert(n->degraded_reasons_.begin(), n->degraded_reasons_.end());
    auto lat = n->latency_ns_;
    if (!lat.empty()) {
      std::sort(lat.begin(), lat.end());
      auto pct = [&](double q) {
        const std::size_t i = std::min(lat.size() - 1, static_cast<std::size_t>(q * (lat.size() - 1) + 0.5));
        return lat[i] / 1e3;
      };
      s.p50_us = pct(0.5);
      s.p99_us = pct(0.99);
      s.max_us = lat.back() / 1e3;
    }
    r.nodes.push_back(std::move(s));
  }
  return r;
}

}  // namespace

namespace detail {
const std::uint64_t* replay_epoch_of(const Context& ctx) {
  const auto* n = dynamic_cast<const RuntimeNode*>(&ctx);
  if (!n || n->rt_.options_.mode != RunMode::kReplay) return nullptr;
  return &n->current_epoch_;
}
std::uint64_t replay_fail_epoch(const Context& ctx) {
  const auto* n = dynamic_cast<const RuntimeNode*>(&ctx);
  return n ? n->rt_.fail_epoch_.load() : kNoEpoch;
}
bool in_run(const Context& ctx) { return dynamic_cast<const RuntimeNode*>(&ctx) != nullptr; }
bool context_run_failed(const Context& ctx) {
  const auto* n = dynamic_cast<const RuntimeNode*>(&ctx);
  if (!n) return false;
  std::lock_guard<std::mutex> lock(n->rt_.error_mu_);
  return n->rt_.error_.is_error();
}
}  // namespace detail

RunResult run_graph(const ValidatedGraph& graph, const RunOptions& options) {
  Runtime rt(graph, options);
  RunResult r = rt.run();
  // The limit is checked once everything has run and closed: the outputs are complete, and the
  // user sees every node's share rather than the first one over the limit.
  const std::optional<double> limit =
      options.max_degraded ? options.max_degraded : graph.spec.max_degraded;
  if (limit && r.status.is_ok() && !r.stopped_by_signal) {
    std::string over;
    for (const NodeStats& n : r.nodes) {
      if (n.degraded == 0 || !(degraded_share(n) > *limit)) continue;
      char buf[128];
      std::snprintf(buf, sizeof buf, "%s'%s' (%s) %.1f %%", over.empty() ? "" : ", ",
                    n.id.c_str(), n.type.c_str(), 100.0 * degraded_share(n));
      over += buf;
    }
    if (!over.empty()) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "%g %%", 100.0 * *limit);
      r.status = Status::error("calls without usable output above max_degraded " +
                               std::string(buf) + " (" +
                               (options.max_degraded ? "--max-degraded" : "the graph's max_degraded") +
                               "): " + over);
    }
  }
  return r;
}

double degraded_share(const NodeStats& n) {
  return n.calls > 0 ? static_cast<double>(n.degraded) / static_cast<double>(n.calls) : 0.0;
}

std::string format_degraded(const RunResult& r) {
  std::string os;
  for (const auto& n : r.nodes) {
    if (n.degraded == 0) continue;
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s (%s): %lld of %lld calls (%.1f %%) without usable output:",
                  n.id.c_str(), n.type.c_str(), static_cast<long long>(n.degraded),
                  static_cast<long long>(n.calls), 100.0 * degraded_share(n));
    os += buf;
    bool first = true;
    for (const auto& [k, v] : n.degraded_reasons) {
      os += (first ? " " : ", ") + k + " " + std::to_string(v);
      first = false;
    }
    os += "\n";
  }
  return os;
}

std::string format_stats(const RunResult& r) {
  std::ostringstream os;
  char buf[512];
  std::snprintf(buf, sizeof buf, "%-18s %-24s %10s %10s %10s %10s %10s %8s\n", "node", "type",
                "calls", "emitted", "p50_us", "p99_us", "max_queue", "dropped");
  os << buf;
  for (const auto& n : r.nodes) {
    std::snprintf(buf, sizeof buf, "%-18s %-24s %10lld %10lld %10.1f %10.1f %10zu %8lld\n",
                  n.id.c_str(), n.type.c_str(), static_cast<long long>(n.calls),
                  static_cast<long long>(n.emitted), n.p50_us, n.p99_us, n.max_queue,
                  static_cast<long long>(n.dropped));
    os << buf;
    for (const auto& [k, v] : n.counters) {
      std::snprintf(buf, sizeof buf, "%-18s   %s = %lld\n", "", k.c_str(), static_cast<long long>(v));
      os << buf;
    }
    for (const auto& [k, v] : n.degraded_reasons) {
      std::snprintf(buf, sizeof buf, "%-18s   degraded.%s = %lld\n", "", k.c_str(),
                    static_cast<long long>(v));
      os << buf;
    }
  }
  std::snprintf(buf, sizeof buf, "wall time %.3f s\n", r.wall_s);
  os << buf;
  return os.str();
}

}  // namespace furrow
