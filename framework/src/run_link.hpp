// SPDX-License-Identifier: Apache-2.0
#pragma once
// Between the executor and the output files (internal to libfurrow): what an OutputFile needs
// to know about the run of the node that owns it. Implemented in executor.cpp.
#include <cstdint>

namespace furrow {
class Context;
namespace detail {

inline constexpr std::uint64_t kNoEpoch = UINT64_MAX;

// Replay: the epoch the node is handling now (nullptr: not in a replay run).
const std::uint64_t* replay_epoch_of(const Context& ctx);
// Replay: the first failing epoch, kNoEpoch if none (or not in a run).
std::uint64_t replay_fail_epoch(const Context& ctx);
// Whether `ctx` is a node of a running executor at all.
bool in_run(const Context& ctx);
bool context_run_failed(const Context& ctx);

}  // namespace detail
}  // namespace furrow
