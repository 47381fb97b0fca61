# Configures features/CMakeLists.txt against stand-in "libraries" (files holding some of the
# symbol names the package looks for) and checks which macros the package defines.
function(case name content expect)
  set(dir "${WORK}/${name}")
  file(REMOVE_RECURSE "${dir}")
  file(MAKE_DIRECTORY "${dir}/lib")
  file(WRITE "${dir}/lib/libdragonpath.so" "${content}")
  execute_process(
    COMMAND ${CMAKE_COMMAND} -S "${CMAKE_CURRENT_LIST_DIR}" -B "${dir}/build"
            "-DDragonPath_DIR=${DragonPath_DIR}" "-DDRAGONPATH_LIBRARY_DIR=${dir}/lib"
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${name}: configure failed:\n${out}\n${err}")
  endif()
  string(REGEX MATCH "defs=\\[[^]]*\\]" got "${out}")
  if(NOT got STREQUAL "defs=[${expect}]")
    message(FATAL_ERROR "${name}: expected defs=[${expect}], got ${got}")
  endif()
  message(STATUS "${name}: ${got}")
endfunction()

# (CMake strings cannot hold NUL: newlines end the stand-in strings instead.)
set(NUL "\n")
string(ASCII 1 SOH)
case(run_half "x${NUL}dp_scene_load_file${NUL}dp_planner_create${NUL}" "")
case(bake "x${NUL}dp_bake_params_default${NUL}dp_scene_bake${NUL}" "DRAGONPATH_BAKE=1")
case(bake_onnx "dp_bake_params_default${NUL}dp_predictor_load${NUL}" "DRAGONPATH_BAKE=1;DRAGONPATH_ONNX=1")
# The headset's build (run + live halves, no bake), and the default build.
case(live "x${NUL}dp_scene_load_file${NUL}dp_world_create${NUL}" "DRAGONPATH_LIVE=1")
case(bake_live_onnx "dp_bake_params_default${NUL}dp_world_create${NUL}dp_predictor_load${NUL}" "DRAGONPATH_BAKE=1;DRAGONPATH_LIVE=1;DRAGONPATH_ONNX=1")
# Only whole strings count: a message naming a function is not the function.
case(message_only "call dp_predictor_load first${SOH}see dp_bake_params_default_x${NUL}dp_world_create_x${NUL}" "")
