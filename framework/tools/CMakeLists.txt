add_executable(furrow furrow_main.cpp cli_common.cpp)
target_link_libraries(furrow PRIVATE furrow_core furrow_warnings)
if(TARGET furrow_eval)
  target_link_libraries(furrow PRIVATE furrow_eval)
  target_compile_definitions(furrow PRIVATE FURROW_HAVE_EVAL=1)
endif()
# The installed binary finds libfurrow in ../lib and its plugins in ../lib/furrow/plugins.
set_target_properties(furrow PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS furrow RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
