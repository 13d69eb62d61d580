// SPDX-License-Identifier: Apache-2.0
#pragma once
// Furrow's message types in Python (docs/python.md): one class per message, read-only fields,
// built with keyword arguments. A packet that arrives from C++ is wrapped, not copied: the
// Python object shares the packet's immutable payload, and an image is a read-only numpy view of
// the cv::Mat. An object made in Python and emitted is shared with C++ the same way.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "furrow/packet.hpp"

namespace furrow::pymod {

namespace pyb = pybind11;

// Registers the message classes (furrow.ImageFrame, furrow.Pose2D, ...) in `m`.
void bind_messages(pyb::module_& m);

// Names of the message types Python can read and make, as in FURROW_MESSAGE_TYPE.
const std::vector<std::string>& message_type_names();

// The packet's payload as a Python object, sharing it (no copy). A type without a Python class
// becomes a furrow.OpaqueMessage that can only be forwarded.
pyb::object to_python(const Packet& packet);

// A message object as a packet stamped `stamp`, sharing the object's payload. `expected` is the
// declared port type ("Any" accepts every message). Throws std::invalid_argument naming both
// types when the object is not of the expected type.
Packet from_python(pyb::handle object, Timestamp stamp, const std::string& expected);

// Read-only numpy view of `mat` kept alive by `owner` (no copy).
pyb::array mat_view(const cv::Mat& mat, pyb::handle owner);
// A cv::Mat header over a numpy array's data (no copy; the array must outlive it), made
// C-contiguous first when its rows are not. uint8, uint16, int16, float32, float64; 2-D, or 3-D
// with up to 4 channels.
cv::Mat mat_of(const pyb::array& array, pyb::array* keep);
// A deep copy of an array as a cv::Mat (for messages made in Python: packets are immutable, so
// the message must not share memory that Python code can still write).
cv::Mat mat_copy(const pyb::array& array);

}  // namespace furrow::pymod
