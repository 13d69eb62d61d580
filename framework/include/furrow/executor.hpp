// SPDX-License-Identifier: Apache-2.0
#pragma once
// Running a validated graph on a oneTBB flow graph. See docs/threading.md.
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "furrow/graph.hpp"
#include "furrow/status.hpp"

namespace furrow {

struct RunResult;

struct RunOptions {
  RunMode mode = RunMode::kReplay;
  int threads = 0;             // 0 = one per core
  bool collect_stats = false;  // per-node latency samples (a little overhead per call)
  std::string trace_file;      // Chrome trace-event JSON, "" = none
  // Set from outside (signal handler) to stop: sources stop, in-flight packets drain, nodes close.
  const std::atomic<bool>* stop_flag = nullptr;
  // A second stop request (the CLI's second Ctrl-C): give up draining at once. Outputs are kept
  // as for a first stop (docs/graph_yaml.md, "Output files").
  const std::atomic<bool>* force_stop_flag = nullptr;
  // After a stop (signal or failure), give up processing what is queued after this long. Nodes
  // still inside a call a moment after that are stuck: every other node is closed, the stuck
  // ones are named in the status, on_stuck is called and the process exits with status 1 (the
  // stuck threads cannot be taken back, so run_graph cannot return).
  double drain_timeout_s = 5.0;
  std::function<void(const RunResult&)> on_stuck;  // e.g. print stats; then _Exit(1)
  // Replay: at most this many source batches in flight before the scheduler waits.
  std::size_t replay_window = 64;
  // Live: pace dataset sources at recorded speed times this factor (0 = as fast as possible).
  double realtime_factor = 1.0;
  // Called every progress_interval_s while the graph runs, from a thread of the executor's own,
  // with the stats so far (the live view shows them): calls and counters since the start,
  // p50/p99/max over the calls since the previous call (latencies need collect_stats), wall_s
  // since the start; status, max_queue and dropped are only in the final RunResult. Must return
  // quickly and must not throw.
  std::function<void(const RunResult&)> on_progress;
  double progress_interval_s = 0.5;
  // Context::degraded(): one warning line per node once more than this share of its calls had no
  // usable output, after at least degraded_warn_min_calls calls (so the first frames do not
  // trigger it). < 0 = never warn.
  double degraded_warn_share = 0.05;
  std::int64_t degraded_warn_min_calls = 20;
  // Fail the run (RunResult::status, after every node closed) when a node degraded on more than
  // this share of its calls. Unset: the graph's `max_degraded` key, if any; otherwise no limit.
  std::optional<double> max_degraded;
};

struct NodeStats {
  std::string id, type;
  std::int64_t calls = 0;    // process()/produce() calls
  std::int64_t emitted = 0;  // packets emitted
  double p50_us = 0, p99_us = 0, max_us = 0;
  std::size_t max_queue = 0;  // deepest input queue seen (live) or pending epochs (replay)
  std::int64_t dropped = 0;   // packets dropped by `latest` edges or sync mismatches
  std::map<std::string, std::int64_t> counters;  // from Context::count and warnings
  // Context::degraded(): calls without usable output, in total and per reason.
  std::int64_t degraded = 0;
  std::map<std::string, std::int64_t> degraded_reasons;
};

struct RunResult {
  Status status;  // error names node id, type and packet stamp
  bool stopped_by_signal = false;
  bool abandoned = false;  // only seen by RunOptions::on_stuck
  double wall_s = 0;
  std::vector<NodeStats> nodes;  // in graph order
};

// Builds every node (calls open()), runs until all sources are exhausted or a stop, then closes
// every node (sinks flush) whatever happened. Never throws for node failures: they are in
// RunResult::status.
RunResult run_graph(const ValidatedGraph& graph, const RunOptions& options);

// Fatal signals (SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT) print which node was running, in
// which call and at which packet stamp (or which plugin library was being loaded), write out
// what output files (furrow/output_file.hpp) still buffer, then end the process by the same
// signal. Also reports a node that calls exit() during a run. Process-wide; the CLI calls it.
void install_crash_handlers();

// The --stats table.
std::string format_stats(const RunResult& result);

// One line per node that reported degraded calls (Context::degraded), "" if none:
//   icr (vo.icr): 452 of 1366 calls (33.1 %) without usable output: no_tracks 400, too_few_tracks 52
// `furrow run` prints it at the end of every run.
std::string format_degraded(const RunResult& result);

// The share of `n`'s calls that were degraded (0 for a node never called).
double degraded_share(const NodeStats& n);

}  // namespace furrow
