# Prints the compile definitions the DragonPath package gives DragonPath::dragonpath.
cmake_minimum_required(VERSION 3.16)
project(dragonpath_features NONE)
find_package(DragonPath CONFIG REQUIRED)
get_target_property(defs DragonPath::dragonpath INTERFACE_COMPILE_DEFINITIONS)
if(NOT defs)
  set(defs "")
endif()
message(STATUS "defs=[${defs}]")
