#include "furrow/plugin.hpp"

FURROW_PLUGIN("stereo")
