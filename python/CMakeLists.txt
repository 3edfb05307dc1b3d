# The compiled parts of the Python package `wakesteer`, installed when scikit-build-core drives the
# build (`pip install .`, SKBUILD set): component "python" only (pyproject.toml), so the C++ SDK's
# install of libwake (headers, CMake config) stays out of the wheel. The Python sources are mapped
# by pyproject.toml's wheel.packages; wakesteer/paths.py finds what is installed here.
# EXCLUDE_FROM_ALL: a plain `cmake --install` (the C++ SDK, tests/install) leaves these out — the
# cached SKBUILD_PLATLIB_DIR of an editable install is pip's long-gone temporary folder, and two
# such installs at once raced on it (ctest -j 2).
set(pkg_dir ${SKBUILD_PLATLIB_DIR}/wakesteer)
set(pkg_binaries wakesteer-sim wakesteer-controller wakesteer-policy-tool)
foreach(tool wakesteer-steady-yaw wakesteer-bench-wake wakesteer-bench-sim wakesteer-mpc-cost wakesteer-bench-mpc
             wakesteer-bench-sign)
  if(TARGET ${tool})
    list(APPEND pkg_binaries ${tool})
  endif()
endforeach()
# Installed binaries find libwake.so beside them (bin/../lib), not in the build tree.
set_target_properties(${pkg_binaries} PROPERTIES INSTALL_RPATH "$ORIGIN/../lib")
install(TARGETS ${pkg_binaries} RUNTIME DESTINATION ${pkg_dir}/bin COMPONENT python EXCLUDE_FROM_ALL)
install(TARGETS libwake LIBRARY DESTINATION ${pkg_dir}/lib COMPONENT python NAMELINK_SKIP EXCLUDE_FROM_ALL)
# The generated message types: a top-level package (the generated code imports itself by name).
install(DIRECTORY ${CMAKE_BINARY_DIR}/lcm_types/python/wakesteer_msgs DESTINATION ${SKBUILD_PLATLIB_DIR}
        COMPONENT python EXCLUDE_FROM_ALL PATTERN __pycache__ EXCLUDE)
# Where an editable install's build tree is (paths.py prefers it: a rebuild is seen at once).
if(SKBUILD_STATE STREQUAL "editable")
  set(pkg_editable True)
else()
  set(pkg_editable False)
endif()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/_build.py CONTENT
"# Written by python/CMakeLists.txt when the package was installed.
BUILD_DIR = \"${CMAKE_BINARY_DIR}\"
EDITABLE = ${pkg_editable}
")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/_build.py DESTINATION ${pkg_dir} COMPONENT python EXCLUDE_FROM_ALL)
