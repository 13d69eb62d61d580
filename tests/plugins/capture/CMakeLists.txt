furrow_add_test(test_capture
  SOURCES
    test_capture_common.cpp
    test_images.cpp
    test_video.cpp
    test_camera.cpp
  LIBS furrow_capture_nodes opencv_imgcodecs opencv_videoio)
