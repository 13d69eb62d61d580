// SPDX-License-Identifier: Apache-2.0
#pragma once
// The message types that nodes exchange. Their names (second argument of FURROW_MESSAGE_TYPE) are
// stable: they appear in YAML error messages, `furrow nodes` and recorded datasets. Units are SI
// (m, rad, s); frames follow the thesis: world x-y on the field plane, vehicle body frame x forward,
// y left, z up, origin at the axle centre on the ground. The timestamp lives on the Packet.
//
// Split by what they need, so a plugin includes only what it uses: furrow/msg/plain.hpp (standard
// library only), furrow/msg/estimate.hpp (+ Eigen: the types with a covariance) and
// furrow/msg/image.hpp (+ OpenCV). This header includes all three.
#include "furrow/msg/estimate.hpp"
#include "furrow/msg/image.hpp"
#include "furrow/msg/plain.hpp"
