// SPDX-License-Identifier: Apache-2.0
#pragma once
// Private to plugins/sim/render: how the AVX2 kernels are compiled. Each kernel is a function with
// the AVX2 target attribute next to a scalar twin; callers pick one with detail::simd_enabled()
// (ground_texture.hpp). The library itself is built for baseline x86-64, so the binary runs on any
// x86-64 CPU. Only "avx2" is enabled, not "fma": no multiply-add contraction, so both versions
// round identically.
#if (defined(__x86_64__) || defined(__i386__)) && defined(__GNUC__)
#define FURROW_SIM_HAVE_AVX2_KERNELS 1
#include <immintrin.h>
#define FURROW_SIM_AVX2 __attribute__((target("avx2")))
#else
#define FURROW_SIM_HAVE_AVX2_KERNELS 0
#endif
