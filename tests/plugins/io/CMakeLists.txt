# Dataset reader/writer and the io nodes (capture.dataset, io.tum_sink, io.record).
if(TARGET furrow_io_nodes)
  furrow_add_test(test_io_dataset
    SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/test_dataset.cpp
    LIBS furrow_io_nodes furrow_dataset)
endif()
