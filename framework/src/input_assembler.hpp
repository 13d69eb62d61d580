// SPDX-License-Identifier: Apache-2.0
#pragma once
// Turns packets arriving on a node's inputs into process() calls, per input policy.
// Internal to the runtime; shared by the executor and the test harness so both behave the same.
#include <deque>
#include <vector>

#include "furrow/graph.hpp"
#include "furrow/node.hpp"

namespace furrow::detail {

class InputAssembler {
 public:
  struct Lane {
    QueuePolicy queue = QueuePolicy::kFifo;
    std::size_t capacity = 0;  // 0 = unbounded (replay)
  };
  InputAssembler() = default;
  InputAssembler(std::size_t inputs, InputPolicy policy, std::vector<Lane> lanes);

  // Returns how many packets this push dropped (a full `latest` lane).
  std::size_t push(std::size_t input, Packet packet);
  // Fills `slots` (one per input, empty = not set) for the next process() call.
  bool pop(std::vector<Packet>& slots, Timestamp& stamp);
  std::size_t depth() const { return depth_; }
  std::size_t depth(std::size_t input) const { return queues_[input].size(); }
  std::size_t dropped() const { return dropped_; }

 private:
  InputPolicy policy_ = InputPolicy::kMerge;
  std::vector<Lane> lanes_;
  std::vector<std::deque<Packet>> queues_;
  std::vector<Packet> latest_;  // kLatest: newest packet seen on each non-primary input
  std::size_t depth_ = 0;
  std::size_t dropped_ = 0;
};

}  // namespace furrow::detail
