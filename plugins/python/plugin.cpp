#include "furrow/plugin.hpp"

FURROW_PLUGIN("python")
