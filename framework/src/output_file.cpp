// SPDX-License-Identifier: Apache-2.0
// OutputFile: see furrow/output_file.hpp for what it guarantees. Here: how.
//
// Each open file has a buffer of whole lines guarded by a spin flag (an atomic_flag, so that the
// fatal-signal handler can try it without blocking). The node appends under the flag and writes
// out itself when the buffer passes kWriteBytes; a background thread writes out every buffer
// every kFlushPeriod and fdatasync()s files written since their last sync every kSyncPeriod. The
// list of open files has its own spin flag.
#include "furrow/output_file.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "furrow/node.hpp"
#include "run_link.hpp"

namespace furrow {

namespace {

using Clock = std::chrono::steady_clock;
constexpr std::size_t kWriteBytes = 64 * 1024;
constexpr auto kFlushPeriod = std::chrono::milliseconds(200);
constexpr auto kSyncPeriod = std::chrono::seconds(1);
constexpr std::size_t kMaxMarks = 1 << 14;

class SpinFlag {
 public:
  void lock() {
    for (int i = 0; flag_.test_and_set(std::memory_order_acquire); ++i) {
      if (i > 64) std::this_thread::yield();
    }
  }
  bool try_lock(int tries) {
    for (int i = 0; i < tries; ++i) {
      if (!flag_.test_and_set(std::memory_order_acquire)) return true;
    }
    return false;
  }
  void unlock() { flag_.clear(std::memory_order_release); }

 private:
  std::atomic_flag flag_ = ATOMIC_FLAG_INIT;
};

// write(2) all of it; false (errno set) on failure.
bool write_all(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

struct OutputFile::Impl {
  SpinFlag mu;
  int fd = -1;
  std::string buffer;        // whole lines not yet written
  std::int64_t written = 0;  // bytes given to write(2)
  std::int64_t lines = 0;
  bool dirty = false;  // written since the last fdatasync
  Clock::time_point synced;
  std::string error;  // first I/O error
  std::filesystem::path path, write_path;
  bool rename_at_close = true;
  Context* ctx = nullptr;
  const std::uint64_t* epoch = nullptr;  // replay: the owning node's current epoch
  // Replay: (epoch, byte offset, lines) where each epoch's lines start, to cut a failed run
  // back to the lines of the epochs before the failing one.
  struct Mark {
    std::uint64_t epoch;
    std::int64_t offset, lines;
  };
  std::deque<Mark> marks;

  // Precondition: mu held.
  void write_out() {
    if (buffer.empty() || fd < 0) return;
    if (!write_all(fd, buffer.data(), buffer.size())) {
      if (error.empty()) error = "write to '" + write_path.string() + "' failed: " + std::strerror(errno);
    }
    written += static_cast<std::int64_t>(buffer.size());
    buffer.clear();
    dirty = true;
  }
  // Signal handler: no allocation, no locks that may be held.
  void write_out_in_signal() {
    if (buffer.empty() || fd < 0) return;
    write_all(fd, buffer.data(), buffer.size());
    written += static_cast<std::int64_t>(buffer.size());
    buffer.clear();
  }
};

namespace {

// Every open file, for the flusher and the crash handler.
class Registry {
 public:
  // Never destroyed: the crash and exit() handlers may use it during static destruction, and
  // its flusher thread simply ends with the process.
  static Registry& get() {
    static Registry* r = new Registry;
    return *r;
  }
  void add(OutputFile::Impl* f) {
    mu_.lock();
    files_.push_back(f);
    mu_.unlock();
    start();
  }
  void remove(OutputFile::Impl* f) {
    mu_.lock();
    files_.erase(std::remove(files_.begin(), files_.end(), f), files_.end());
    mu_.unlock();
  }
  void flush_all(bool sync) {
    mu_.lock();
    const auto now = Clock::now();
    for (OutputFile::Impl* f : files_) {
      f->mu.lock();
      f->write_out();
      if (sync && f->dirty && now - f->synced >= kSyncPeriod && f->fd >= 0) {
        ::fdatasync(f->fd);
        f->dirty = false;
        f->synced = now;
      }
      f->mu.unlock();
    }
    mu_.unlock();
  }
  void flush_in_signal() {
    if (!mu_.try_lock(1 << 20)) return;
    for (OutputFile::Impl* f : files_) {
      if (!f->mu.try_lock(1 << 20)) continue;  // its owner crashed inside write_line
      f->write_out_in_signal();
      f->mu.unlock();
    }
    mu_.unlock();
  }

 private:
  void start() {
    std::lock_guard<std::mutex> lock(thread_mu_);
    if (thread_.joinable() || quit_) return;
    thread_ = std::thread([this] {
      pthread_setname_np(pthread_self(), "furrow-flush");
      std::unique_lock<std::mutex> lock(thread_mu_);
      while (!quit_) {
        cv_.wait_for(lock, kFlushPeriod, [this] { return quit_; });
        lock.unlock();
        flush_all(true);
        lock.lock();
      }
    });
  }
  SpinFlag mu_;
  std::vector<OutputFile::Impl*> files_;
  std::mutex thread_mu_;
  std::condition_variable cv_;
  bool quit_ = false;
  std::thread thread_;
};

Status open_impl(OutputFile::Impl& f, const std::filesystem::path& path, bool rename) {
  if (f.fd >= 0) return Status::error("output file '" + f.path.string() + "' is already open");
  f.path = path;
  f.write_path = path;
  if (rename) f.write_path += ".partial";
  f.rename_at_close = rename;
  std::error_code ec;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
  std::error_code is_dir_ec;
  if (std::filesystem::is_directory(path, is_dir_ec)) {
    return Status::error("cannot write '" + path.string() + "': it is a folder");
  }
  const int fd = ::open(f.write_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    return Status::error("cannot write '" + f.write_path.string() + "': " + std::strerror(errno));
  }
  f.fd = fd;
  f.buffer.clear();
  f.written = 0;
  f.lines = 0;
  f.error.clear();
  f.dirty = false;
  f.synced = Clock::now();
  f.marks.clear();
  Registry::get().add(&f);
  return Status::ok();
}

}  // namespace

OutputFile::OutputFile() : impl_(std::make_unique<Impl>()) {}
// The Impl (what the registry points to) stays where it is; `other` gets a fresh, closed one.
OutputFile::OutputFile(OutputFile&& other) noexcept
    : impl_(std::exchange(other.impl_, std::make_unique<Impl>())) {}

OutputFile::~OutputFile() {
  if (impl_->fd < 0) return;
  Registry::get().remove(impl_.get());
  impl_->write_out();
  ::close(impl_->fd);
  impl_->fd = -1;
}

Status OutputFile::open(Context& ctx, const std::filesystem::path& path) {
  Status st = open_impl(*impl_, path, true);
  if (!st) return st;
  impl_->mu.lock();
  impl_->ctx = &ctx;
  impl_->epoch = detail::replay_epoch_of(ctx);
  impl_->mu.unlock();
  return st;
}

Status OutputFile::open(const std::filesystem::path& path) { return open_impl(*impl_, path, true); }

Status OutputFile::open_in_place(const std::filesystem::path& path) {
  return open_impl(*impl_, path, false);
}

void OutputFile::write_line(std::string_view line) {
  Impl& f = *impl_;
  f.mu.lock();
  if (f.fd < 0) {
    f.mu.unlock();
    return;
  }
  // Lines written outside an epoch (a header at open) are never cut.
  if (f.epoch && *f.epoch != detail::kNoEpoch &&
      (f.marks.empty() || f.marks.back().epoch != *f.epoch)) {
    if (f.marks.size() >= kMaxMarks) f.marks.pop_front();
    f.marks.push_back({*f.epoch, f.written + static_cast<std::int64_t>(f.buffer.size()), f.lines});
  }
  f.buffer.append(line.data(), line.size());
  f.buffer.push_back('\n');
  ++f.lines;
  if (f.buffer.size() >= kWriteBytes) f.write_out();
  f.mu.unlock();
}

Status OutputFile::status() const {
  impl_->mu.lock();
  Status st = impl_->error.empty() ? Status::ok() : Status::error(impl_->error);
  impl_->mu.unlock();
  return st;
}

Status OutputFile::close() {
  Impl& f = *impl_;
  if (f.fd < 0) return Status::ok();
  Registry::get().remove(&f);
  const bool failed = f.ctx && detail::context_run_failed(*f.ctx);
  f.mu.lock();
  std::string cut;
  if (failed && f.epoch) {
    // Replay: keep only the lines of epochs before the first failing one.
    const std::uint64_t fail = detail::replay_fail_epoch(*f.ctx);
    auto it = std::find_if(f.marks.begin(), f.marks.end(),
                           [&](const Impl::Mark& m) { return m.epoch >= fail; });
    if (fail != detail::kNoEpoch && it != f.marks.end()) {
      const std::int64_t keep = it->offset;
      const std::int64_t dropped = f.lines - it->lines;
      if (keep >= f.written) {
        f.buffer.resize(static_cast<std::size_t>(keep - f.written));
      } else {
        f.buffer.clear();
        if (::ftruncate(f.fd, keep) != 0 && f.error.empty()) {
          f.error = "cannot cut '" + f.write_path.string() + "' back: " + std::strerror(errno);
        }
        ::lseek(f.fd, keep, SEEK_SET);
        f.written = keep;
      }
      f.lines = it->lines;
      cut = " (" + std::to_string(dropped) + " line(s) of packets after the failing one cut off)";
    }
  }
  f.write_out();
  if (::fdatasync(f.fd) != 0 && f.error.empty() && errno != EINVAL) {
    f.error = "cannot sync '" + f.write_path.string() + "': " + std::strerror(errno);
  }
  if (::close(f.fd) != 0 && f.error.empty()) {
    f.error = "cannot close '" + f.write_path.string() + "': " + std::strerror(errno);
  }
  f.fd = -1;
  const std::string error = f.error;
  f.mu.unlock();
  if (!error.empty()) return Status::error(error);
  if (!f.rename_at_close) return Status::ok();
  if (failed) {
    if (f.ctx) {
      f.ctx->info("the run failed: its " + std::to_string(f.lines) + " line(s) are kept in '" +
                  f.write_path.string() + "'" + cut + "; '" + f.path.string() +
                  "' was left as it was");
    }
    return Status::ok();
  }
  std::error_code ec;
  std::filesystem::rename(f.write_path, f.path, ec);
  if (ec) {
    return Status::error("cannot rename '" + f.write_path.string() + "' to '" + f.path.string() +
                         "': " + ec.message());
  }
  return Status::ok();
}

bool OutputFile::is_open() const { return impl_->fd >= 0; }
const std::filesystem::path& OutputFile::path() const { return impl_->path; }
const std::filesystem::path& OutputFile::write_path() const { return impl_->write_path; }
std::int64_t OutputFile::lines() const { return impl_->lines; }

bool run_failed(const Context& ctx) { return detail::context_run_failed(ctx); }

namespace detail {
void flush_outputs_now() { Registry::get().flush_in_signal(); }
}  // namespace detail

}  // namespace furrow
