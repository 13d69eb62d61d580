// SPDX-License-Identifier: Apache-2.0
#pragma once
// Writing a plugin: one shared library, any number of node types.
//
//   // plugins/myarea/my_node.cpp
//   class MyNode : public furrow::Node { ... };
//   FURROW_REGISTER_NODE(MyNode, "myarea.my_node")
//
//   // plugins/myarea/plugin.cpp (exactly one per library)
//   FURROW_PLUGIN("myarea")
//
// FURROW_PLUGIN defines the library's single exported symbol, the extern "C" entry point
// `furrow_plugin_entry`, returning a descriptor with the ABI version, framework version, compiler
// id and the registered node types. Registration lines fill a registry that is private to the
// library (hidden symbol), so two plugins never see each other's registries. Build with the CMake
// helper furrow_add_plugin(), which hides every other symbol.
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "furrow/node.hpp"
#include "furrow/version.hpp"

extern "C" {
struct FurrowPluginDescriptor {
  std::uint32_t abi_major;
  std::uint32_t abi_minor;
  const char* framework_version;
  const char* compiler_id;
  const char* plugin_name;
  std::size_t node_type_count;
  const furrow::NodeTypeInfo* node_types;
};
typedef const FurrowPluginDescriptor* (*FurrowPluginEntryFn)(void);
}

#define FURROW_PLUGIN_ENTRY_SYMBOL "furrow_plugin_entry"

namespace furrow::detail {

__attribute__((visibility("hidden"))) inline std::vector<NodeTypeInfo>& local_node_types() {
  static std::vector<NodeTypeInfo> types;
  return types;
}

template <class N>
bool register_node(const char* type_name) {
  local_node_types().push_back(make_node_type<N>(type_name));
  return true;
}

}  // namespace furrow::detail

#define FURROW_CONCAT_INNER(a, b) a##b
#define FURROW_CONCAT(a, b) FURROW_CONCAT_INNER(a, b)

// Registers node class `Class` under the stable type name `type_name` in this library.
#define FURROW_REGISTER_NODE(Class, type_name)                                          \
  namespace {                                                                           \
  [[maybe_unused]] const bool FURROW_CONCAT(furrow_registered_, __LINE__) =             \
      ::furrow::detail::register_node<Class>(type_name);                                \
  }

// Defines the plugin entry point. Use once per shared library.
#define FURROW_PLUGIN(plugin_name)                                                           \
  extern "C" __attribute__((visibility("default"))) const FurrowPluginDescriptor*            \
  furrow_plugin_entry(void);                                                                 \
  static_assert(std::is_same_v<decltype(&furrow_plugin_entry), FurrowPluginEntryFn>,         \
                "furrow_plugin_entry must keep the signature of FurrowPluginEntryFn");       \
  extern "C" __attribute__((visibility("default"))) const FurrowPluginDescriptor*            \
  furrow_plugin_entry(void) {                                                                \
    static const FurrowPluginDescriptor descriptor = {                                       \
        FURROW_PLUGIN_ABI_MAJOR,                                                             \
        FURROW_PLUGIN_ABI_MINOR,                                                             \
        FURROW_VERSION_STRING,                                                               \
        FURROW_COMPILER_ID,                                                                  \
        plugin_name,                                                                         \
        ::furrow::detail::local_node_types().size(),                                         \
        ::furrow::detail::local_node_types().data()};                                        \
    return &descriptor;                                                                      \
  }
