#include <furrow/plugin.hpp>

FURROW_PLUGIN("example_threshold")
