# Header-only helpers shared by the processes and cores (command-line parsing; angles.h, the one angle
# wrapping for C and C++).
add_library(wakesteer_common INTERFACE)
target_include_directories(wakesteer_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# The bus's message signatures (libsodium's HMAC-SHA-256) and the processes' signed LCM. Only the
# processes' LCM layers link them: the cores stay ignorant of LCM and of keys.
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium>=1.0.16)
add_library(wakesteer_signing STATIC src/signing.c)
target_include_directories(wakesteer_signing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wakesteer_signing PRIVATE PkgConfig::SODIUM)
wakesteer_strict(wakesteer_signing)
add_library(wakesteer_signed_lcm STATIC src/signed_lcm.cpp)
target_link_libraries(wakesteer_signed_lcm PUBLIC wakesteer_signing PkgConfig::LCM)
wakesteer_strict(wakesteer_signed_lcm)
