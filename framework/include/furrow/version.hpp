// SPDX-License-Identifier: Apache-2.0
#pragma once
// Framework version and plugin ABI version (see docs/plugin_abi.md for the policy).
//
// ABI major: bumped when a change breaks already-built plugins (layout of NodeTypeInfo,
//   ContractInfo, Packet, messages, the Node vtable). The loader refuses another major.
// ABI minor: bumped when something is added that old plugins do not use. The loader accepts plugins
//   built against an older or equal minor and refuses a newer one (it may rely on what this
//   runtime lacks).
#define FURROW_VERSION_STRING "0.1.0"
// 2: PortInfo::type_param (Contract::output_typed_by) changed the layout of ContractInfo.
// 3: NodeTypeInfo::specialize (types whose ports come from their parameters, python.node).
#ifndef FURROW_PLUGIN_ABI_MAJOR
#define FURROW_PLUGIN_ABI_MAJOR 3
#endif
// Minor 1: Context::degraded(), appended to the Context vtable (plugins built for 2.0 never call
// it; a 2.1 plugin is refused by a 2.0 runtime, which lacks it).
//   Also OutputFile, run_failed() and seconds_to_ns() (helpers old plugins do not use).
#ifndef FURROW_PLUGIN_ABI_MINOR
#define FURROW_PLUGIN_ABI_MINOR 1
#endif

// The compiler and standard library a plugin was built with: C++ types cross the plugin
// boundary, so both sides must agree on the C++ ABI.
#include <cstddef>  // defines the standard library's configuration macros
#if defined(_LIBCPP_VERSION)
#define FURROW_COMPILER_ID "libc++"
#elif defined(_GLIBCXX_USE_CXX11_ABI) && _GLIBCXX_USE_CXX11_ABI
#define FURROW_COMPILER_ID "libstdc++-cxx11"
#else
#define FURROW_COMPILER_ID "libstdc++-pre-cxx11"
#endif

namespace furrow {
inline constexpr unsigned kAbiMajor = FURROW_PLUGIN_ABI_MAJOR;
inline constexpr unsigned kAbiMinor = FURROW_PLUGIN_ABI_MINOR;
inline constexpr const char* kVersion = FURROW_VERSION_STRING;
}  // namespace furrow
