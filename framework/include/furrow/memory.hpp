// SPDX-License-Identifier: Apache-2.0
#pragma once
// Allocator settings for streaming processes (the furrow CLI, benchmarks that should measure what
// a graph run sees).
#include <cstdlib>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace furrow {

// glibc hands large blocks (frames, pyramids, DFT buffers: > 128 KiB) out as fresh mmaps and gives
// a freed heap top back to the kernel, so every frame page-faults on memory it freed a moment ago:
// 222k page faults and 18 % more CPU on the field-test replay (docs/performance.md). Keep freed
// memory in the heap for the next frame instead; the process then holds its peak, which a
// streaming graph reaches in its first frames. A user's GLIBC_TUNABLES take precedence.
inline void keep_freed_memory() {
#if defined(__GLIBC__)
  if (std::getenv("GLIBC_TUNABLES") != nullptr) return;
  mallopt(M_MMAP_THRESHOLD, 16 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
}

}  // namespace furrow
