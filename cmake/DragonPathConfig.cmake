# CMake package for DragonPath: find_package(DragonPath CONFIG REQUIRED), then link
# DragonPath::dragonpath. Point DragonPath_DIR at this folder. The library is looked up in
# DRAGONPATH_LIBRARY_DIR (default: <repo>/target/release, where `cargo build --release` puts it).
include_guard(GLOBAL)
get_filename_component(_dragonpath_root "${CMAKE_CURRENT_LIST_DIR}/.." ABSOLUTE)
if(NOT DEFINED DRAGONPATH_LIBRARY_DIR)
  set(DRAGONPATH_LIBRARY_DIR "${_dragonpath_root}/target/release")
endif()
find_library(DRAGONPATH_LIBRARY NAMES dragonpath PATHS "${DRAGONPATH_LIBRARY_DIR}" NO_DEFAULT_PATH)
if(NOT DRAGONPATH_LIBRARY)
  set(DragonPath_FOUND FALSE)
  set(DragonPath_NOT_FOUND_MESSAGE "libdragonpath not found in ${DRAGONPATH_LIBRARY_DIR}: run `cargo build --release` first")
  return()
endif()
add_library(DragonPath::dragonpath SHARED IMPORTED)
set_target_properties(DragonPath::dragonpath PROPERTIES
  IMPORTED_LOCATION "${DRAGONPATH_LIBRARY}"
  INTERFACE_INCLUDE_DIRECTORIES "${_dragonpath_root}/include"
  INTERFACE_COMPILE_DEFINITIONS "DRAGONPATH_BAKE=1;DRAGONPATH_ONNX=1")
set(DragonPath_FOUND TRUE)
