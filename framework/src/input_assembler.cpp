// SPDX-License-Identifier: Apache-2.0
#include "input_assembler.hpp"

#include <algorithm>

namespace furrow::detail {

InputAssembler::InputAssembler(std::size_t inputs, InputPolicy policy, std::vector<Lane> lanes)
    : policy_(policy), lanes_(std::move(lanes)), queues_(inputs), latest_(inputs) {
  lanes_.resize(inputs);
}

std::size_t InputAssembler::push(std::size_t input, Packet packet) {
  if (policy_ == InputPolicy::kLatest && input != 0) {
    // Non-primary inputs of a `latest` node only ever need their newest packet.
    latest_[input] = std::move(packet);
    return 0;
  }
  std::size_t dropped = 0;
  auto& q = queues_[input];
  const Lane& lane = lanes_[input];
  if (lane.queue == QueuePolicy::kLatest && lane.capacity > 0) {
    while (q.size() >= lane.capacity) {
      q.pop_front();
      --depth_;
      ++dropped;
    }
  }
  q.push_back(std::move(packet));
  ++depth_;
  dropped_ += dropped;
  return dropped;
}

bool InputAssembler::pop(std::vector<Packet>& slots, Timestamp& stamp) {
  const std::size_t n = queues_.size();
  slots.assign(n, Packet());
  switch (policy_) {
    case InputPolicy::kMerge: {
      int best = -1;
      for (std::size_t i = 0; i < n; ++i) {
        if (queues_[i].empty()) continue;
        if (best < 0 || queues_[i].front().stamp() < queues_[best].front().stamp()) {
          best = static_cast<int>(i);
        }
      }
      if (best < 0) return false;
      stamp = queues_[best].front().stamp();
      slots[best] = std::move(queues_[best].front());
      queues_[best].pop_front();
      --depth_;
      return true;
    }
    case InputPolicy::kSync: {
      for (;;) {
        Timestamp newest = 0;
        bool first = true;
        for (const auto& q : queues_) {
          if (q.empty()) return false;
          if (first || q.front().stamp() > newest) newest = q.front().stamp();
          first = false;
        }
        bool all_equal = true;
        for (auto& q : queues_) {
          // A head older than the newest head can never be matched: inputs arrive in time order.
          while (!q.empty() && q.front().stamp() < newest) {
            q.pop_front();
            --depth_;
            ++dropped_;
          }
          if (q.empty()) return false;
          all_equal = all_equal && q.front().stamp() == newest;
        }
        if (all_equal) {
          for (std::size_t i = 0; i < n; ++i) {
            slots[i] = std::move(queues_[i].front());
            queues_[i].pop_front();
            --depth_;
          }
          stamp = newest;
          return true;
        }
      }
    }
    case InputPolicy::kLatest: {
      if (n == 0 || queues_[0].empty()) return false;
      slots[0] = std::move(queues_[0].front());
      queues_[0].pop_front();
      --depth_;
      stamp = slots[0].stamp();
      for (std::size_t i = 1; i < n; ++i) slots[i] = latest_[i];
      return true;
    }
  }
  return false;
}

}  // namespace furrow::detail
