# SPDX-License-Identifier: Apache-2.0
# The `furrow` Python module (docs/python.md): pybind11 (Debian pybind11-dev, BSD-3) over
# Debian's python3 (python3-dev) and numpy (python3-numpy). The package is laid out in the build
# tree as it is installed, so `PYTHONPATH=build/python python3 -c "import furrow"` works, and the
# python.node plugin (plugins/python) finds the module next to its own folder in both trees.
#
# Debian's interpreter is the one the module is built for (its numpy is python3-numpy): an
# interpreter found first on PATH (pyenv, a venv) would bring other headers and no numpy.
# Relative to the prefix: Debian's python3 searches /usr/lib/python3/dist-packages.
set(FURROW_PYTHON_INSTALL_DIR "lib/python3/dist-packages" CACHE STRING
    "Where the furrow Python package is installed, relative to the prefix")

foreach(_t furrow_vo_core furrow_fusion_core furrow_stereo_core furrow_dataset furrow_eval)
  if(NOT TARGET ${_t})
    message(STATUS "Python module: skipped (needs ${_t}; build every plugin area)")
    return()
  endif()
endforeach()
set(_pkg ${CMAKE_BINARY_DIR}/python/furrow)
pybind11_add_module(furrow_pymodule MODULE NO_EXTRAS
  src/module.cpp
  src/messages.cpp
  src/python_node.cpp
  src/math_bindings.cpp
  ${PROJECT_SOURCE_DIR}/framework/tools/cli_common.cpp)
set_target_properties(furrow_pymodule PROPERTIES
  OUTPUT_NAME _furrow
  LIBRARY_OUTPUT_DIRECTORY ${_pkg}
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(furrow_pymodule PRIVATE src ${PROJECT_SOURCE_DIR}/framework/tools)
target_link_libraries(furrow_pymodule PRIVATE
  furrow_core furrow_eval furrow_dataset furrow_vo_core furrow_fusion_core furrow_stereo_core
  furrow_warnings)
# Installed: find libfurrow in <prefix>/<libdir> from <prefix>/<FURROW_PYTHON_INSTALL_DIR>/furrow.
file(RELATIVE_PATH _rel /p/${FURROW_PYTHON_INSTALL_DIR}/furrow /p/${CMAKE_INSTALL_LIBDIR})
set_target_properties(furrow_pymodule PROPERTIES INSTALL_RPATH "$ORIGIN/${_rel}")

file(GLOB _py_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/furrow/*.py)
foreach(_f ${_py_files})
  get_filename_component(_n ${_f} NAME)
  configure_file(${_f} ${_pkg}/${_n} COPYONLY)
endforeach()

install(TARGETS furrow_pymodule LIBRARY DESTINATION ${FURROW_PYTHON_INSTALL_DIR}/furrow)
install(FILES ${_py_files} DESTINATION ${FURROW_PYTHON_INSTALL_DIR}/furrow)
# The python.node plugin imports this module: build it whenever the plugin is built.
if(TARGET furrow_python)
  add_dependencies(furrow_python furrow_pymodule)
endif()
