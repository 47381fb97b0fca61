cmake_minimum_required(VERSION 3.16)
project(dragonpath_cpp_test CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(DragonPath 0.1 CONFIG REQUIRED)
add_executable(test_wrapper test_wrapper.cpp)
target_compile_options(test_wrapper PRIVATE -Wall -Wextra -Wpedantic -Werror)
target_link_libraries(test_wrapper PRIVATE DragonPath::dragonpath)
# The committed fixture models, found from any build directory.
target_compile_definitions(test_wrapper PRIVATE DRAGONPATH_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/../fixtures")
enable_testing()
add_test(NAME wrapper COMMAND test_wrapper)

# A binary built through the package needs the library by its SONAME, not by the build path
# (else it breaks once shipped): its DT_NEEDED must be the bare libdragonpath.so.
find_program(READELF readelf)
if(CMAKE_SYSTEM_NAME STREQUAL "Linux" AND READELF)
  add_test(NAME needed_is_the_bare_soname
    COMMAND sh -c "'${READELF}' -d '$<TARGET_FILE:test_wrapper>' | grep -F 'NEEDED' | grep -F '[libdragonpath.so]' && ! '${READELF}' -d '$<TARGET_FILE:test_wrapper>' | grep -F 'NEEDED' | grep -F '/libdragonpath'")
endif()

# DRAGONPATH_BAKE / DRAGONPATH_LIVE / DRAGONPATH_ONNX follow the library's exported symbols: the package is
# configured against stand-in files with and without them.
add_test(NAME feature_macros_follow_the_library
  COMMAND ${CMAKE_COMMAND} -DDragonPath_DIR=${DragonPath_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/features
          -P ${CMAKE_CURRENT_SOURCE_DIR}/features/run.cmake)
