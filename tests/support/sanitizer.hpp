// SPDX-License-Identifier: Apache-2.0
#pragma once
// Which sanitizer this test binary was built with (FURROW_SANITIZE, docs/testing.md), so that a
// test that cannot mean anything under one skips itself and says why, next to its own code,
// instead of a list of names in setup.sh. GCC defines __SANITIZE_ADDRESS__ / __SANITIZE_THREAD__;
// clang (the fuzz tree) answers __has_feature instead. UBSan always comes with ASan here.
#include <gtest/gtest.h>

#if defined(__has_feature)
#define FURROW_TEST_HAS_FEATURE(x) __has_feature(x)
#else
#define FURROW_TEST_HAS_FEATURE(x) 0
#endif

namespace furrow::test {

#if defined(__SANITIZE_ADDRESS__) || FURROW_TEST_HAS_FEATURE(address_sanitizer)
inline constexpr bool kAddressSanitizer = true;
#else
inline constexpr bool kAddressSanitizer = false;
#endif

#if defined(__SANITIZE_THREAD__) || FURROW_TEST_HAS_FEATURE(thread_sanitizer)
inline constexpr bool kThreadSanitizer = true;
#else
inline constexpr bool kThreadSanitizer = false;
#endif

}  // namespace furrow::test

// In a TEST body: skip when built with AddressSanitizer (+ UBSan) and print the reason.
#define FURROW_SKIP_UNDER_ASAN(reason)                                \
  do {                                                                \
    if (::furrow::test::kAddressSanitizer) {                          \
      GTEST_SKIP() << "not run under AddressSanitizer: " << (reason); \
    }                                                                 \
  } while (0)

// The same for ThreadSanitizer.
#define FURROW_SKIP_UNDER_TSAN(reason)                               \
  do {                                                               \
    if (::furrow::test::kThreadSanitizer) {                          \
      GTEST_SKIP() << "not run under ThreadSanitizer: " << (reason); \
    }                                                                \
  } while (0)

// Either sanitizer (a measurement of time or memory means nothing under any of them).
#define FURROW_SKIP_UNDER_SANITIZER(reason) \
  do {                                      \
    FURROW_SKIP_UNDER_ASAN(reason);         \
    FURROW_SKIP_UNDER_TSAN(reason);         \
  } while (0)
