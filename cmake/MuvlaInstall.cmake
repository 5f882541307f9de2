# `cmake --install build [--prefix DIR]`: the layer libraries, their headers, the `muvla` binary,
# the Python package, and an exported CMake package, so that another project does
#   find_package(muvla REQUIRED)
#   target_link_libraries(app PRIVATE muvla::eval)
# (examples/custom_policy; test/install/install_test.sh builds it against an installed muvla).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(MUVLA_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/muvla)
set(MUVLA_PYTHON_INSTALL_DIR lib/python3/dist-packages CACHE STRING
    "muvla: where the Python package goes, relative to the install prefix")

install(TARGETS muvla_core muvla_sim muvla_data muvla_model muvla_train muvla_eval muvla_diag muvla_serve
                muvla_cli muvla_torch muvla_mujoco muvla_warnings
        EXPORT muvlaTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS muvla RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/src/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/muvla
        FILES_MATCHING PATTERN "*.h")
install(EXPORT muvlaTargets NAMESPACE muvla:: DESTINATION ${MUVLA_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/muvlaConfig.cmake.in
                              ${CMAKE_BINARY_DIR}/muvlaConfig.cmake INSTALL_DESTINATION ${MUVLA_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_BINARY_DIR}/muvlaConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/muvlaConfig.cmake ${CMAKE_BINARY_DIR}/muvlaConfigVersion.cmake
        DESTINATION ${MUVLA_CMAKE_DIR})
if(MUVLA_BUILD_PYTHON)
  install(TARGETS _muvla LIBRARY DESTINATION ${MUVLA_PYTHON_INSTALL_DIR}/muvla)
  file(GLOB MUVLA_PYTHON_FILES ${PROJECT_SOURCE_DIR}/python/muvla/*.py)
  install(FILES ${MUVLA_PYTHON_FILES} DESTINATION ${MUVLA_PYTHON_INSTALL_DIR}/muvla)
endif()
