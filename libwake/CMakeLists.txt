# libwake: the steady wake model with its advection-delay layer, a C ABI over C++17.
add_library(libwake SHARED
  src/config.cpp
  src/turbine.cpp
  src/turbine_csv.cpp
  src/catalog.cpp
  src/farm.cpp
  src/delay.cpp
  src/reach.cpp)
add_library(libwake::libwake ALIAS libwake)
set_target_properties(libwake PROPERTIES
  OUTPUT_NAME wake                       # libwake.so
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON
  EXPORT_NAME libwake)
target_compile_definitions(libwake PRIVATE LIBWAKE_BUILDING)
target_include_directories(libwake PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(libwake PUBLIC c_std_99)
wakesteer_strict(libwake)
# No errno from the maths functions: sqrt and friends compile to single instructions (nothing here
# reads errno; invalid inputs are rejected before they reach the formulas).
target_compile_options(libwake PRIVATE -fno-math-errno)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS libwake EXPORT libwakeTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/libwake DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT libwakeTargets NAMESPACE libwake:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/libwake)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/libwakeConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/libwakeConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/libwake)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/libwakeConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/libwakeConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/libwakeConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/libwake)
install(FILES ${PROJECT_SOURCE_DIR}/python/wakesteer/libwake/__init__.py DESTINATION ${CMAKE_INSTALL_DATADIR}/libwake/python/libwake)
