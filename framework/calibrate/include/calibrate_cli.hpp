// SPDX-License-Identifier: Apache-2.0
#pragma once
// `furrow calibrate`: chessboard calibration of one camera or a stereo pair, and the
// disparity -> range curve fit of thesis 5.5. See docs/calibration.md.
#include <ostream>
#include <string>
#include <vector>

namespace furrow::calibrate {

// `args` are the words after `calibrate`. Returns 0 on success, 1 on a data error (no images,
// board not found in enough images, unreadable file), 2 on a usage error.
int run_calibrate_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace furrow::calibrate
