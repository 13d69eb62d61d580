// SPDX-License-Identifier: Apache-2.0
#pragma once
// `furrow import`: turn an outside recording (an image folder, a list of images, a video, an
// EuRoC/ASL folder or a TUM RGB-D sequence, with its stamps, ground truth and calibration) into
// a Furrow dataset folder (docs/dataset.md "Importing a recording"). Every option can also be
// written in an import spec YAML (`furrow import SPEC.yaml`), which keeps a rig's facts with their
// reasons in one file; options on the command line override the spec.
//
// The verb's library is furrow_import_cli (plugins/io/import/import.cmake); the `furrow` binary
// links it when it is built. Its namespace is furrow::importer (`import` is a C++20 keyword).
#include <ostream>
#include <string>
#include <vector>

namespace furrow::importer {

// Returns the process exit status: 0 done, 1 the import failed (bad input: the message names the
// file and line), 2 bad usage.
int run_import_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

// The --help text.
std::string import_usage();

}  // namespace furrow::importer
