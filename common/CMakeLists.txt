# Header-only helpers shared by the processes and cores (command-line parsing; angles.h, the one angle
# wrapping for C and C++).
add_library(wakesteer_common INTERFACE)
target_include_directories(wakesteer_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
