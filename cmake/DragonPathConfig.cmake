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

# Which halves the library was built with (cargo features `bake`, `onnx`), read from the
# library itself so the macros cannot disagree with the binary that is linked: its exported
# symbol names are NUL-terminated strings in the file (ELF .dynstr, PE export names, Mach-O
# symbols with a leading underscore), and file(STRINGS) finds them without nm, a compiler or
# running anything (works when cross-compiling). A name only counts as a whole string, so a
# message mentioning it does not. `dp_bake_params_default` exists only with `bake`,
# `dp_predictor_load` only with `onnx`.
file(STRINGS "${DRAGONPATH_LIBRARY}" _dragonpath_features
  REGEX "^_?(dp_bake_params_default|dp_predictor_load|dp_world_create)$")
set(DragonPath_HAS_BAKE FALSE)
set(DragonPath_HAS_ONNX FALSE)
set(DragonPath_HAS_LIVE FALSE)
set(_dragonpath_defs "")
if(_dragonpath_features MATCHES "dp_bake_params_default")
  set(DragonPath_HAS_BAKE TRUE)
  list(APPEND _dragonpath_defs "DRAGONPATH_BAKE=1")
endif()
if(_dragonpath_features MATCHES "dp_world_create")
  set(DragonPath_HAS_LIVE TRUE)
  list(APPEND _dragonpath_defs "DRAGONPATH_LIVE=1")
endif()
if(_dragonpath_features MATCHES "dp_predictor_load")
  set(DragonPath_HAS_ONNX TRUE)
  list(APPEND _dragonpath_defs "DRAGONPATH_ONNX=1")
endif()

add_library(DragonPath::dragonpath SHARED IMPORTED)
set_target_properties(DragonPath::dragonpath PROPERTIES
  IMPORTED_LOCATION "${DRAGONPATH_LIBRARY}"
  INTERFACE_INCLUDE_DIRECTORIES "${_dragonpath_root}/include"
  INTERFACE_COMPILE_DEFINITIONS "${_dragonpath_defs}")
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  # The library's SONAME (build.rs): executables record this bare name, not the build path.
  set_target_properties(DragonPath::dragonpath PROPERTIES IMPORTED_SONAME "libdragonpath.so")
endif()
set(DragonPath_FOUND TRUE)
