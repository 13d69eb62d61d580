# io: dataset folders (docs/dataset.md). `furrow_dataset` is the streaming reader/writer library
# that the nodes, the `furrow sim` verb and the tests share; the plugin holds capture.dataset,
# io.tum_sink and io.record.
add_library(furrow_dataset STATIC dataset.cpp)
add_library(Furrow::dataset ALIAS furrow_dataset)
set_target_properties(furrow_dataset PROPERTIES
  POSITION_INDEPENDENT_CODE ON
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
# Code includes "io/dataset.hpp".
target_include_directories(furrow_dataset PUBLIC ${PROJECT_SOURCE_DIR}/plugins)
target_link_libraries(furrow_dataset
  PUBLIC Furrow::furrow opencv_core opencv_imgcodecs
  PRIVATE yaml-cpp furrow_warnings)

furrow_add_plugin(io SOURCES
  capture_dataset.cpp
  tum_sink.cpp
  record.cpp
  plugin.cpp
  LIBS furrow_dataset)
