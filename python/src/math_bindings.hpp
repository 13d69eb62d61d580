// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <pybind11/pybind11.h>

namespace furrow::pymod {
// furrow.vo, furrow.fusion, furrow.stereo: the core math on numpy arrays.
void bind_math(pybind11::module_& m);
}  // namespace furrow::pymod
