// SPDX-License-Identifier: Apache-2.0
#include "furrow/plugin.hpp"

FURROW_PLUGIN("fusion")
