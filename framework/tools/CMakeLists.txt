add_executable(furrow furrow_main.cpp cli_common.cpp freeze.cpp)
target_link_libraries(furrow PRIVATE furrow_core yaml-cpp furrow_warnings)
# Verbs implemented by libraries elsewhere in the tree, each exposing
#   int furrow::<verb>::run_<verb>_cli(const std::vector<std::string>&, std::ostream&, std::ostream&)
# in the header <verb>_cli.hpp of its include path (see furrow_main.cpp); `import` is in
# furrow::importer (a C++20 keyword cannot name a namespace safely).
foreach(_verb eval sim calibrate ab view import)
  if(TARGET furrow_${_verb}_cli)
    string(TOUPPER ${_verb} _VERB)
    target_link_libraries(furrow PRIVATE furrow_${_verb}_cli)
    target_compile_definitions(furrow PRIVATE FURROW_HAVE_${_VERB}_CLI=1)
  endif()
endforeach()
# The installed binary finds libfurrow in ../lib and its plugins in ../lib/furrow/plugins.
set_target_properties(furrow PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS furrow RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
