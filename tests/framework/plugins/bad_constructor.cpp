// SPDX-License-Identifier: Apache-2.0
// A plugin library whose static constructor misbehaves before furrow ever calls it: built twice,
// BAD_CONSTRUCTOR_EXIT=1 calls exit(0), otherwise it dereferences a null pointer. The tests put
// it in a plugin folder that a graph does not use (tests/framework/test_faults.cpp).
#include <cstdlib>

#include "furrow/plugin.hpp"

namespace {
struct Boom {
  Boom() {
#if BAD_CONSTRUCTOR_EXIT
    std::exit(0);
#else
    volatile int* volatile null = nullptr;  // volatile: the compiler cannot prove it null and drop the store
    *null = 1;
#endif
  }
};
const Boom boom;
}  // namespace

FURROW_PLUGIN("bad_constructor")
