# WakeSteer LCM message set (package wakesteer_msgs). lcm-gen runs at build time into this
# directory's build tree; generated code never enters the source tree or git.
#
#   wakesteer_lcm_c       static library of the generated C types (+ PkgConfig::LCM)
#   wakesteer_lcm_cpp     INTERFACE: generated C++ headers (+ PkgConfig::LCM, check.hpp, channels.h)
#   wakesteer_lcm_check   static library: C API of the message checks (wakesteer_msgs/check.h)
#   wakesteer_lcm_python  generated Python package at <build>/lcm_types/python/wakesteer_msgs/
#                         (+ wakesteer_msgs.channels); part of ALL
#   wakesteer_lcm_java    <build>/lcm_types/java/wakesteer_msgs.jar: the Java types for lcm-spy
#                         (tools/wakesteer spy) and wakesteer_spy.ChannelList; part of ALL when
#                         liblcm-java's lcm.jar and a JDK are found, skipped (one message) if not
#
# One .lcm file per type in msg/, named after the type.
set(WAKESTEER_MSG_TYPES
  header_t
  farm_measurements_t
  inflow_truth_t
  inflow_estimate_t
  yaw_command_t
  yaw_rate_action_t
  sim_control_t
  sim_state_t
  controller_status_t
  flow_snapshot_t)
set(WAKESTEER_MSG_TYPES ${WAKESTEER_MSG_TYPES} PARENT_SCOPE)

set(msg_dir ${CMAKE_CURRENT_SOURCE_DIR}/msg)
set(gen_c ${CMAKE_CURRENT_BINARY_DIR}/c)
set(gen_cpp ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(gen_py ${CMAKE_CURRENT_BINARY_DIR}/python)

# Every .lcm file must be listed above (a forgotten one would silently not be generated).
file(GLOB found RELATIVE ${msg_dir} CONFIGURE_DEPENDS ${msg_dir}/*.lcm)
foreach(f IN LISTS found)
  string(REGEX REPLACE "\\.lcm$" "" t ${f})
  if(NOT t IN_LIST WAKESTEER_MSG_TYPES)
    message(FATAL_ERROR "lcm_types/msg/${f} is not listed in WAKESTEER_MSG_TYPES")
  endif()
endforeach()

set(lcm_files "")
set(c_sources "")
set(c_headers "")
set(cpp_headers "")
set(py_files ${gen_py}/wakesteer_msgs/__init__.py)
foreach(t IN LISTS WAKESTEER_MSG_TYPES)
  list(APPEND lcm_files ${msg_dir}/${t}.lcm)
  list(APPEND c_sources ${gen_c}/wakesteer_msgs_${t}.c)
  list(APPEND c_headers ${gen_c}/wakesteer_msgs_${t}.h)
  list(APPEND cpp_headers ${gen_cpp}/wakesteer_msgs/${t}.hpp)
  list(APPEND py_files ${gen_py}/wakesteer_msgs/${t}.py)
endforeach()

# Each language is regenerated from scratch, so a removed type leaves no stale file behind.
add_custom_command(
  OUTPUT ${c_sources} ${c_headers}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${gen_c}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_c}
  COMMAND ${LCM_GEN} -c --c-cpath ${gen_c} --c-hpath ${gen_c} ${lcm_files}
  DEPENDS ${lcm_files}
  COMMENT "lcm-gen: C types"
  VERBATIM)
add_custom_command(
  OUTPUT ${cpp_headers}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${gen_cpp}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_cpp}
  COMMAND ${LCM_GEN} -x --cpp-std c++11 --cpp-hpath ${gen_cpp} ${lcm_files}
  DEPENDS ${lcm_files}
  COMMENT "lcm-gen: C++ types"
  VERBATIM)
add_custom_command(
  OUTPUT ${py_files} ${gen_py}/wakesteer_msgs/channels.py
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${gen_py}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_py}
  COMMAND ${LCM_GEN} -p --ppath ${gen_py} ${lcm_files}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/python/channels.py
          ${gen_py}/wakesteer_msgs/channels.py
  DEPENDS ${lcm_files} ${CMAKE_CURRENT_SOURCE_DIR}/python/channels.py
  COMMENT "lcm-gen: Python types"
  VERBATIM)

# One target drives the C/C++ generation; the libraries depend on it (so the rules never run twice).
add_custom_target(wakesteer_lcm_gen DEPENDS ${c_sources} ${c_headers} ${cpp_headers})
add_custom_target(wakesteer_lcm_python ALL DEPENDS ${py_files} ${gen_py}/wakesteer_msgs/channels.py)

# Generated C: compiled without warnings (not our code). Its headers are SYSTEM for consumers, so
# strict targets that include them are not failed by generated code.
add_library(wakesteer_lcm_c STATIC ${c_sources})
add_dependencies(wakesteer_lcm_c wakesteer_lcm_gen)
target_compile_options(wakesteer_lcm_c PRIVATE -w)
target_include_directories(wakesteer_lcm_c SYSTEM PUBLIC ${gen_c})
target_include_directories(wakesteer_lcm_c PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wakesteer_lcm_c PUBLIC PkgConfig::LCM)
# LCM's coretypes decode doubles through int64_t pointers (lcm_coretypes.h): that breaks the
# strict-aliasing rule, and at -O2/-O3 GCC then keeps a decoded double array's old contents
# (seen here: a value-initialised yaw_command_t decoded to zeros). Everything that includes the
# generated code is built without that assumption.
target_compile_options(wakesteer_lcm_c PUBLIC -fno-strict-aliasing)

# Generated C++ is header-only. check.hpp reads the enum constants from the generated C headers,
# so their directory is exported too (headers only; nothing of wakesteer_lcm_c is linked).
add_library(wakesteer_lcm_cpp INTERFACE)
add_dependencies(wakesteer_lcm_cpp wakesteer_lcm_gen)
target_include_directories(wakesteer_lcm_cpp SYSTEM INTERFACE ${gen_cpp} ${gen_c})
target_include_directories(wakesteer_lcm_cpp INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wakesteer_lcm_cpp INTERFACE PkgConfig::LCM)
target_compile_options(wakesteer_lcm_cpp INTERFACE -fno-strict-aliasing)  # see wakesteer_lcm_c

add_library(wakesteer_lcm_check STATIC src/check.cpp)
target_link_libraries(wakesteer_lcm_check PUBLIC wakesteer_lcm_c)
wakesteer_strict(wakesteer_lcm_check)

# Java: the same types for lcm-spy, which finds a channel's class by fingerprint on its CLASSPATH.
# Optional: without lcm.jar (Debian liblcm-java) or a JDK (>= 11) everything else still builds.
find_package(Java 11 COMPONENTS Development QUIET)
pkg_get_variable(lcm_java_classpath lcm-java classpath)   # Debian's lcm-java.pc: .../lcm.jar
find_file(LCM_JAR lcm.jar HINTS ${lcm_java_classpath} PATHS /usr/share/java /usr/local/share/java
          DOC "liblcm-java's lcm.jar (lcm-spy and the LCM Java runtime)")
set(java_missing "")
if(NOT EXISTS "${LCM_JAR}")
  list(APPEND java_missing "lcm.jar (Debian liblcm-java)")
endif()
if(NOT Java_FOUND OR NOT Java_JAVAC_EXECUTABLE OR NOT Java_JAR_EXECUTABLE)
  list(APPEND java_missing "a JDK >= 11 (Debian default-jdk-headless)")
endif()
if(java_missing)
  list(JOIN java_missing " and " java_missing)
  message(STATUS "lcm_types: no Java types for lcm-spy: ${java_missing} not found; tools/wakesteer spy will not work")
else()
  set(gen_java ${CMAKE_CURRENT_BINARY_DIR}/java)
  set(java_jar ${gen_java}/wakesteer_msgs.jar)
  set(java_sources "")
  foreach(t IN LISTS WAKESTEER_MSG_TYPES)
    list(APPEND java_sources ${gen_java}/src/wakesteer_msgs/${t}.java)
  endforeach()
  set(channel_list ${CMAKE_CURRENT_SOURCE_DIR}/java/wakesteer_spy/ChannelList.java)
  # --release 11: classes any JRE >= 11 runs (lcm.jar itself is Java 8). Generated code compiles
  # without warnings (not ours); ChannelList with all of them, fatal.
  add_custom_command(
    OUTPUT ${java_jar}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${gen_java}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_java}/src ${gen_java}/classes
    COMMAND ${LCM_GEN} --java --jpath ${gen_java}/src ${lcm_files}
    COMMAND ${Java_JAVAC_EXECUTABLE} --release 11 -nowarn -encoding UTF-8 -cp ${LCM_JAR}
            -d ${gen_java}/classes ${java_sources}
    COMMAND ${Java_JAVAC_EXECUTABLE} --release 11 -Xlint:all -Werror -encoding UTF-8
            -cp ${LCM_JAR}:${gen_java}/classes -d ${gen_java}/classes ${channel_list}
    COMMAND ${Java_JAR_EXECUTABLE} cf ${java_jar} -C ${gen_java}/classes .
    DEPENDS ${lcm_files} ${channel_list}
    COMMENT "lcm-gen: Java types (wakesteer_msgs.jar)"
    VERBATIM)
  add_custom_target(wakesteer_lcm_java ALL DEPENDS ${java_jar})
endif()
