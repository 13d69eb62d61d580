# SPDX-License-Identifier: Apache-2.0
# ctest build.no_opencv_headers: the plugins that handle no images must not need OpenCV's headers
# (docs/writing_plugins.md, "Message types and their headers"). Preprocesses each of their
# sources with the include path they would have without OpenCV (framework/include, the CLI
# front framework/cli, plugins/, Eigen) and -H, and fails if a file cannot be preprocessed (an #include <opencv2/...> is not
# found there) or if -H lists any OpenCV header (a system whose default path holds one).
#   cmake -DCXX=... -DSOURCE_DIR=... -DEIGEN_DIRS=a|b -DAREAS=fusion|control -P this file
string(REPLACE "|" ";" _areas "${AREAS}")
string(REPLACE "|" ";" _eigen "${EIGEN_DIRS}")
set(_flags -std=c++17 -E -H -I${SOURCE_DIR}/framework/include -I${SOURCE_DIR}/framework/cli
           -I${SOURCE_DIR}/plugins)
foreach(_d ${_eigen})
  list(APPEND _flags -isystem ${_d})
endforeach()
set(_files)
foreach(_a ${_areas})
  # An entry "sim/power_tiller_model" names one file pair; a bare area takes the whole folder.
  if(_a MATCHES "/")
    file(GLOB _f ${SOURCE_DIR}/plugins/${_a}.cpp ${SOURCE_DIR}/plugins/${_a}.hpp)
  else()
    file(GLOB_RECURSE _f ${SOURCE_DIR}/plugins/${_a}/*.cpp ${SOURCE_DIR}/plugins/${_a}/*.hpp)
  endif()
  if(NOT _f)
    message(FATAL_ERROR "no sources for '${_a}' under ${SOURCE_DIR}/plugins")
  endif()
  list(APPEND _files ${_f})
endforeach()
set(_bad 0)
foreach(_f ${_files})
  execute_process(COMMAND ${CXX} ${_flags} -x c++ ${_f} -o /dev/null
                  RESULT_VARIABLE _rc ERROR_VARIABLE _err OUTPUT_QUIET)
  string(REGEX MATCHALL "[^\n]*opencv[^\n]*" _cv "${_err}")
  if(NOT _rc EQUAL 0 OR _cv)
    file(RELATIVE_PATH _rel ${SOURCE_DIR} ${_f})
    string(REGEX MATCHALL "(In file included from|fatal error)[^\n]*" _why "${_err}")
    list(JOIN _why "\n  " _why)
    list(JOIN _cv "\n  " _cv)
    message(SEND_ERROR "${_rel} needs OpenCV headers:\n  ${_why}\n  ${_cv}")
    math(EXPR _bad "${_bad} + 1")
  endif()
endforeach()
list(LENGTH _files _n)
if(_bad GREATER 0)
  message(FATAL_ERROR "${_bad} of ${_n} files need OpenCV headers")
endif()
message(STATUS "${_n} files of ${AREAS} preprocess without OpenCV")
