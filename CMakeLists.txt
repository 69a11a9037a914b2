# eyeray: physically based near-infrared eye images with exact analytic ground truth.
cmake_minimum_required(VERSION 3.22)
project(eyeray VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(EYERAY_BUILD_TESTS "Build the tests" ON)
option(EYERAY_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(EYERAY_BUILD_PYTHON "Build the Python library (import eyeray; pybind11, Debian's python3)" ON)
option(EYERAY_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer, -O1 -g (docs/fuzzing.md)" OFF)
option(EYERAY_FUZZ "Build the libFuzzer targets of fuzz/ (clang), the libraries instrumented for them (docs/fuzzing.md)" OFF)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PNG REQUIRED)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenEXR 3 REQUIRED)
find_package(assimp REQUIRED)

add_compile_options(-Wall -Wextra -Wpedantic)
# The sanitizer build (scripts/sanitize.sh, build-sanitize/): every target of this tree, the
# libraries, tests and fuzz targets; outside libraries (Embree, TBB, assimp, ...) are not
# instrumented. -O1 after the build type's flags, so that it wins.
if(EYERAY_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -O1 -g)
  add_link_options(-fsanitize=address,undefined)
endif()
# libFuzzer's coverage instrumentation on everything; only the fuzz programs link libFuzzer
# itself (-fsanitize=fuzzer, fuzz/CMakeLists.txt), the others the sanitizers' no-op hooks.
if(EYERAY_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "EYERAY_FUZZ needs clang for libFuzzer: -DCMAKE_CXX_COMPILER=clang++")
  endif()
  if(NOT EYERAY_SANITIZE)
    message(FATAL_ERROR "EYERAY_FUZZ needs EYERAY_SANITIZE=ON (the sanitizers' runtime serves the coverage hooks)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
add_compile_definitions(EYERAY_VERSION="${PROJECT_VERSION}")

# ---- the library: one target per module ---------------------------------------------------
# Dependencies point one way (README, "Build graph"):
#   core <- model <- truth, render, sensor, io <- scene <- exchange <- pipeline <- apps, python
# Each module is compiled against a view of include/eyeray/ that holds only its own headers and
# those of the modules below it (symbolic links under build/module-views/), so that an include
# of a module above or beside it fails to compile, not just to link (tests/layering/).
# Position-independent throughout, so that the Python extension can link the modules.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(EYERAY_MODULE_VIEWS ${CMAKE_BINARY_DIR}/module-views)

# eyeray_module(NAME SOURCES src... DEPENDS module... [PUBLIC_LIBS lib...] [PRIVATE_LIBS lib...])
function(eyeray_module name)
  cmake_parse_arguments(M "" "" "SOURCES;DEPENDS;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  # Every module this one may see: itself, its dependencies and theirs.
  set(visible ${name})
  foreach(dep ${M_DEPENDS})
    get_property(dep_visible GLOBAL PROPERTY EYERAY_VISIBLE_${dep})
    if(NOT dep_visible)
      message(FATAL_ERROR "eyeray module ${name}: dependency ${dep} is not defined (yet)")
    endif()
    list(APPEND visible ${dep_visible})
  endforeach()
  list(REMOVE_DUPLICATES visible)
  set_property(GLOBAL PROPERTY EYERAY_VISIBLE_${name} ${visible})
  set(view ${EYERAY_MODULE_VIEWS}/${name}/eyeray)
  file(REMOVE_RECURSE ${view})
  file(MAKE_DIRECTORY ${view})
  foreach(m ${visible})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/include/eyeray/${m} ${view}/${m} SYMBOLIC)
  endforeach()
  add_library(eyeray_${name} STATIC ${M_SOURCES})
  target_include_directories(eyeray_${name} PRIVATE ${EYERAY_MODULE_VIEWS}/${name})
  list(TRANSFORM M_DEPENDS PREPEND eyeray_ OUTPUT_VARIABLE dep_targets)
  target_link_libraries(eyeray_${name} PUBLIC ${dep_targets} ${M_PUBLIC_LIBS} PRIVATE ${M_PRIVATE_LIBS})
endfunction()

eyeray_module(core
  SOURCES src/core/errors.cpp src/core/math.cpp src/core/sphere_overlaps.cpp
  PUBLIC_LIBS Eigen3::Eigen)
eyeray_module(model
  SOURCES src/model/eye.cpp src/model/camera.cpp src/model/led.cpp src/model/motion.cpp
          src/model/sphere_paths.cpp src/model/eyelids.cpp src/model/eyelashes.cpp
          src/model/periocular.cpp src/model/head_shape.cpp src/model/face_geometry.cpp
  DEPENDS core)
eyeray_module(truth
  SOURCES src/truth/ellipse.cpp src/truth/ground_truth.cpp src/truth/pupil_area.cpp
  DEPENDS model)
eyeray_module(render
  SOURCES src/render/embree_scene.cpp src/render/coverage.cpp src/render/sampling.cpp
          src/render/cornea_lighting.cpp src/render/iris_texture.cpp src/render/iris_relief.cpp src/render/skin_detail.cpp
          src/render/conjunctiva.cpp
          src/render/materials.cpp src/render/subsurface.cpp src/render/frontal_texture.cpp src/render/camera_rays.cpp src/render/fundus.cpp src/render/integrator.cpp
  DEPENDS model
  PRIVATE_LIBS embree TBB::tbb)
eyeray_module(sensor
  SOURCES src/sensor/random_variates.cpp src/sensor/sensor.cpp src/sensor/optics.cpp
  DEPENDS model
  PRIVATE_LIBS TBB::tbb)
eyeray_module(io
  SOURCES src/io/atomic_file.cpp src/io/input_file.cpp src/io/png.cpp src/io/exr.cpp src/io/mesh_file.cpp
  DEPENDS model
  PRIVATE_LIBS PNG::PNG OpenEXR::OpenEXR assimp::assimp)
eyeray_module(scene
  SOURCES src/scene/json_reader.cpp src/scene/parse.cpp src/scene/cross_checks.cpp
          src/scene/sections/camera.cpp src/scene/sections/eye.cpp src/scene/sections/eyelashes.cpp
          src/scene/sections/eyelids.cpp src/scene/sections/face.cpp src/scene/sections/head.cpp
          src/scene/sections/head_mesh.cpp src/scene/sections/leds.cpp src/scene/sections/motion.cpp
          src/scene/sections/render.cpp src/scene/sections/sensor.cpp src/scene/sections/truth.cpp
          src/scene/build.cpp src/scene/motion.cpp
  DEPENDS truth render sensor io
  PUBLIC_LIBS nlohmann_json::nlohmann_json)
eyeray_module(exchange
  SOURCES src/exchange/truth_json.cpp src/exchange/etsimul.cpp
  DEPENDS scene)
eyeray_module(pipeline
  SOURCES src/pipeline/render_job.cpp src/pipeline/scene_renderer.cpp src/pipeline/dataset.cpp
          src/pipeline/sequence.cpp src/pipeline/render_memory.cpp
  DEPENDS exchange)

# The whole library, for the front ends, the tests and the benchmarks: every module, and the
# public headers of all of them.
add_library(eyeray INTERFACE)
target_include_directories(eyeray INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(eyeray INTERFACE eyeray_pipeline)
# ---- the command-line program -------------------------------------------------------------
add_executable(eyeray_cli apps/eyeray/main.cpp)
set_target_properties(eyeray_cli PROPERTIES OUTPUT_NAME eyeray)
target_link_libraries(eyeray_cli PRIVATE eyeray CLI11::CLI11)

# ---- tests ---------------------------------------------------------------------------------
if(EYERAY_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# The fuzz targets' corpus replay (a test) and, with EYERAY_FUZZ, the fuzz programs.
if(EYERAY_BUILD_TESTS OR EYERAY_FUZZ)
  add_subdirectory(fuzz)
endif()
if(EYERAY_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(EYERAY_BUILD_PYTHON)
  add_subdirectory(python)
endif()
