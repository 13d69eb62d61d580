// SPDX-License-Identifier: Apache-2.0
// A shared library that is not a Furrow plugin: no furrow_plugin_entry.
extern "C" __attribute__((visibility("default"))) int fixture_not_a_plugin(int x) { return x + 1; }
