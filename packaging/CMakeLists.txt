# SPDX-License-Identifier: Apache-2.0
# Install layout and the Debian package (docs/deploy.md).
#
#   <prefix>/bin/furrow                      the CLI; finds ../lib/furrow/plugins by itself
#   <prefix>/lib/libfurrow.so.*              the runtime
#   <prefix>/lib/furrow/plugins/*.so         node plugins
#   <prefix>/share/furrow/{graphs,scenarios,experiments,scripts}
#   <prefix>/share/doc/furrow/               README and docs/
#   <prefix>/lib/systemd/system/furrow@.service
#   <prefix>/include/furrow, <prefix>/lib/cmake/Furrow   for out-of-tree plugins
#
# `cpack -G DEB` (in the build folder) makes furrow_<version>_<arch>.deb installing under /usr.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/scenarios/ DESTINATION ${CMAKE_INSTALL_DATADIR}/furrow/scenarios)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/experiments/ DESTINATION ${CMAKE_INSTALL_DATADIR}/furrow/experiments)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/furrow)
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/furrow)
# Debian's machine-readable copyright file (Apache-2.0), where dpkg and lintian look for it.
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/debian/copyright DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/furrow)
# Relative to the prefix so a temporary-prefix install stays inside it; /usr/lib/systemd/system in
# the package.
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/systemd/furrow@.service DESTINATION lib/systemd/system)

set(CPACK_PACKAGE_NAME furrow)
set(CPACK_PACKAGE_VENDOR "Furrow developers")
set(CPACK_PACKAGE_CONTACT "Furrow developers <furrow@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_RESOURCE_FILE_LICENSE ${PROJECT_SOURCE_DIR}/LICENSE)
# Library dependencies from the binaries themselves (dpkg-shlibdeps), so the package asks for
# exactly the OpenCV/TBB/yaml-cpp/ZeroMQ sonames it was linked against; libfurrow itself is in
# the package.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS ${PROJECT_BINARY_DIR}/lib)
# Plots of `furrow eval` and `furrow ab`; adduser for the service user.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "adduser")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "python3-matplotlib, python3-numpy")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${CMAKE_CURRENT_SOURCE_DIR}/debian/postinst)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
