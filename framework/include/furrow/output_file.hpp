// SPDX-License-Identifier: Apache-2.0
#pragma once
// OutputFile: how every Furrow sink writes a result file (util.csv_sink, io.tum_sink, io.record's
// CSVs, ...). One mechanism, so that every output behaves the same way when a run ends badly:
//
// - While the run goes on, lines go to `<path>.partial` next to the final name, in whole lines:
//   they are written out at the latest about 0.2 s after they were written by the node (a
//   background flusher, also for a sink that has gone quiet) and synced to the disk about once a
//   second. A SIGKILL, a crash or a power cut loses at most that last fraction of a second, and
//   never leaves half a line (a fatal signal caught by install_crash_handlers writes out the
//   rest).
// - The final name is not touched until the end: a run that ends well (all data, or stopped
//   with Ctrl-C / SIGTERM, once or twice) renames `<path>.partial` over `<path>` at close(),
//   atomically. A run that fails (a node error, a crash, a drain timeout) keeps its lines in
//   `<path>.partial` and leaves `<path>`, an earlier good result, as it was.
// - In replay mode a failed run's `.partial` holds exactly the lines of the packets before the
//   failing one in data order, in every run and for any thread count (lines written by sinks on
//   other branches for later packets are cut off at close()).
// Outside a run (no Context, or the test harness) close() always renames.
//
// Thread safety: one node uses one OutputFile (write_line from its process() calls); the
// flusher and the crash handler synchronise with it internally.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "furrow/status.hpp"

namespace furrow {

class Context;

class OutputFile {
 public:
  OutputFile();
  ~OutputFile();  // without close(): what was written stays in the .partial file
  OutputFile(OutputFile&& other) noexcept;  // the open file moves along
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  // Opens `<path>.partial` for writing (folders are created, a stale .partial from an earlier
  // run is replaced). `ctx` is the node's: it ties the file to its run (see above).
  Status open(Context& ctx, const std::filesystem::path& path);
  Status open(const std::filesystem::path& path);
  // For a file inside a folder that is itself renamed into place at the end (io.record's
  // `<dir>.partial/`): written under its own name, same flushing, no rename.
  Status open_in_place(const std::filesystem::path& path);

  // Appends `line` and a newline. I/O errors are kept: see status().
  void write_line(std::string_view line);
  // The first write error ("" path: ok).
  Status status() const;
  // Flushes, syncs and closes; renames (or keeps .partial, see above). Idempotent.
  Status close();

  bool is_open() const;
  const std::filesystem::path& path() const;        // the final name
  const std::filesystem::path& write_path() const;  // where lines go while open
  std::int64_t lines() const;                       // lines written so far

  struct Impl;  // (public only so that the flusher in output_file.cpp can name it)

 private:
  std::unique_ptr<Impl> impl_;
};

// True once the run that `ctx` belongs to has failed (a node error, a crash report, a drain
// timeout); false outside a run. For sinks that write results in their own way (a dataset folder):
// keep a failed run's output aside rather than replacing an earlier result.
bool run_failed(const Context& ctx);

namespace detail {
// Writes what every open OutputFile buffers (try-locks only: usable from a signal handler).
void flush_outputs_now();
}  // namespace detail

}  // namespace furrow
