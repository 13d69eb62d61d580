# SPDX-License-Identifier: Apache-2.0
# capture: camera (V4L2 through OpenCV), stereo camera pair, video file and image-sequence
# sources (thesis 4.3, 5.2, 7.1). Timestamp files, frame-gap counting and live pacing are plain
# C++ in capture_common so the tests call them directly.
furrow_add_plugin(capture SOURCES
  capture_common.cpp
  camera_node.cpp
  stereo_camera_node.cpp
  video_node.cpp
  images_node.cpp
  plugin.cpp
  LIBS opencv_videoio opencv_imgcodecs opencv_imgproc)
target_include_directories(furrow_capture_nodes PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
