// SPDX-License-Identifier: Apache-2.0
#include "furrow/node.hpp"

#include <cstring>

namespace furrow {

const char* to_string(Concurrency c) { return c == Concurrency::kSerial ? "serial" : "reentrant"; }

const char* to_string(InputPolicy p) {
  switch (p) {
    case InputPolicy::kMerge: return "merge";
    case InputPolicy::kSync: return "sync";
    case InputPolicy::kLatest: return "latest";
  }
  return "?";
}

const char* to_string(RunMode m) { return m == RunMode::kReplay ? "replay" : "live"; }

namespace {
template <class Ports>
int index_by_key(const Ports& ports, const void* key) {
  for (std::size_t i = 0; i < ports.size(); ++i) {
    if (ports[i].key == key) return static_cast<int>(i);
  }
  return -1;
}
template <class Ports>
int index_by_name(const Ports& ports, std::string_view name) {
  for (std::size_t i = 0; i < ports.size(); ++i) {
    if (ports[i].name == name) return static_cast<int>(i);
  }
  return -1;
}
}  // namespace

int ContractInfo::input_index(const void* key) const { return index_by_key(inputs, key); }
int ContractInfo::output_index(const void* key) const { return index_by_key(outputs, key); }
int ContractInfo::input_index(std::string_view name) const { return index_by_name(inputs, name); }
int ContractInfo::output_index(std::string_view name) const { return index_by_name(outputs, name); }

const ParamInfo* ContractInfo::param(std::string_view name) const {
  for (const auto& p : params) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

int InputSet::index_of(const void* key, const char* name) const {
  int i = contract_->input_index(key);
  if (i < 0) i = contract_->input_index(std::string_view(name));
  if (i < 0) {
    throw PacketTypeError("node type '" + contract_->type_name + "' has no input port '" + name +
                          "' (declare it in declare())");
  }
  return i;
}

std::uint32_t OutputSet::index_of(const void* key, const char* name) const {
  int i = contract_->output_index(key);
  if (i < 0) i = contract_->output_index(std::string_view(name));
  if (i < 0) {
    throw PacketTypeError("node type '" + contract_->type_name + "' has no output port '" + name +
                          "' (declare it in declare())");
  }
  return static_cast<std::uint32_t>(i);
}

}  // namespace furrow
