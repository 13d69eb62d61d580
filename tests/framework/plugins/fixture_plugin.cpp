// SPDX-License-Identifier: Apache-2.0
#include "furrow/plugin.hpp"

#ifndef FIXTURE_PLUGIN_NAME
#define FIXTURE_PLUGIN_NAME "fixture"
#endif

FURROW_PLUGIN(FIXTURE_PLUGIN_NAME)

// The compile definitions of the ABI fixtures must reach version.hpp (it only sets defaults).
#if defined(FIXTURE_EXPECT_ABI_MAJOR) && FURROW_PLUGIN_ABI_MAJOR != FIXTURE_EXPECT_ABI_MAJOR
#error "version.hpp did not honour the FURROW_PLUGIN_ABI_MAJOR override"
#endif
#if defined(FIXTURE_EXPECT_ABI_MINOR) && FURROW_PLUGIN_ABI_MINOR != FIXTURE_EXPECT_ABI_MINOR
#error "version.hpp did not honour the FURROW_PLUGIN_ABI_MINOR override"
#endif
