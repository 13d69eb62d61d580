#include "furrow/plugin.hpp"

FURROW_PLUGIN("undistort")
