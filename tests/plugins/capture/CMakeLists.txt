# SPDX-License-Identifier: Apache-2.0
furrow_add_test(test_capture
  SOURCES
    test_capture_common.cpp
    test_images.cpp
    test_video.cpp
    test_camera.cpp
  LIBS furrow_capture_nodes opencv_imgcodecs opencv_videoio)
# capture.images -> io.record -> capture.dataset through the real plugins (skips without io).
furrow_add_test(test_capture_roundtrip
  SOURCES test_images_record_replay.cpp
  LIBS Furrow::furrow opencv_imgcodecs opencv_imgproc)

