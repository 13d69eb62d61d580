// SPDX-License-Identifier: Apache-2.0
#pragma once
// The message types that hold images or image geometry (OpenCV): camera frames, tracked
// features, the stereo tag. Conventions: furrow/messages.hpp.
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "furrow/packet.hpp"

namespace furrow::msg {

// One camera image. `image` is never modified after the packet is made.
struct ImageFrame {
  std::string camera;      // camera id from the dataset or the capture node, e.g. "down"
  std::int64_t index = 0;  // frame number in its stream
  cv::Mat image;
};

// Two images grabbed together (stereo station), rectified or raw.
struct ImagePair {
  ImageFrame left;
  ImageFrame right;
};

// One tracked feature between two frames; its unit is that of the field holding it.
struct Track {
  cv::Point2f prev;
  cv::Point2f cur;
  float quality = 0.f;  // 0..1, larger is better (from forward-backward and residual checks)
  std::int64_t id = 0;
  int age = 0;  // frames this feature has been tracked
};

// What pixel and ground flow share: the tracks between two consecutive frames of one camera.
// Not a message type itself: the two fields differ in unit, and the graph validator compares
// port types, so each unit has its own type and a miswiring fails at load time.
struct FlowTracks {
  std::string camera;
  double dt = 0.0;  // seconds between the two frames
  std::vector<Track> tracks;
  double confidence = 0.0;  // 0..1 for the whole field
};

// Pixel flow: prev/cur in pixels (u right, v down) of the camera's undistorted image of
// `image_size`. vo.klt, vo.phase_correlation and vo.opencv_baseline emit it.
struct FlowField : FlowTracks {
  cv::Size image_size;
};

// Ground flow: prev/cur in metres on the ground plane in the vehicle body frame (x forward, y
// left, origin at the axle centre): `prev` in body(k-1), `cur` the same ground point in body(k).
// vo.ground_projection emits it; vo.icr, vo.rigid_motion and vo.arc_motion take it.
struct GroundFlow : FlowTracks {};

// Tag (red ball) seen by the stereo station.
struct TagObservation {
  bool found = false;
  double confidence = 0.0;
  cv::Point2d left_px, right_px;  // pixel of the tag centre in each image
  double disparity = 0.0;         // px
  double match_score = 0.0;
  double pan_angle = 0.0;         // rad, pan platform angle when the pair was taken
};

}  // namespace furrow::msg

FURROW_MESSAGE_TYPE(furrow::msg::ImageFrame, "ImageFrame")
FURROW_MESSAGE_TYPE(furrow::msg::ImagePair, "ImagePair")
FURROW_MESSAGE_TYPE(furrow::msg::FlowField, "FlowField")
FURROW_MESSAGE_TYPE(furrow::msg::GroundFlow, "GroundFlow")
FURROW_MESSAGE_TYPE(furrow::msg::TagObservation, "TagObservation")
