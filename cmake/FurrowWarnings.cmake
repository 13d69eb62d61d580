# SPDX-License-Identifier: Apache-2.0
# Warnings are carried by a target, not global flags.
add_library(furrow_warnings INTERFACE)
target_compile_options(furrow_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
