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

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PNG REQUIRED)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenEXR 3 REQUIRED)
find_package(assimp REQUIRED)

add_compile_options(-Wall -Wextra -Wpedantic)

# ---- the library -------------------------------------------------------------------------
add_library(eyeray
  src/core/errors.cpp
  src/core/math.cpp
  src/model/eye.cpp
  src/model/camera.cpp
  src/model/led.cpp
  src/model/motion.cpp
  src/model/sphere_paths.cpp
  src/model/eyelids.cpp
  src/model/eyelashes.cpp
  src/model/periocular.cpp
  src/model/head_shape.cpp
  src/model/face_geometry.cpp
  src/truth/ellipse.cpp
  src/truth/ground_truth.cpp
  src/truth/pupil_area.cpp
  src/scene/json_reader.cpp
  src/scene/parse.cpp
  src/scene/build.cpp
  src/scene/motion.cpp
  src/io/atomic_file.cpp
  src/io/truth_json.cpp
  src/io/etsimul.cpp
  src/io/png.cpp
  src/io/exr.cpp
  src/io/mesh_file.cpp
  src/render/embree_scene.cpp
  src/render/coverage.cpp
  src/render/sampling.cpp
  src/render/cornea_lighting.cpp
  src/render/iris_texture.cpp
  src/render/skin_detail.cpp
  src/sensor/random_variates.cpp
  src/sensor/sensor.cpp
  src/render/materials.cpp
  src/render/integrator.cpp
  src/pipeline/render_job.cpp
  src/pipeline/scene_renderer.cpp
  src/pipeline/dataset.cpp
  src/pipeline/sequence.cpp
)
target_include_directories(eyeray PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(eyeray PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json PRIVATE PNG::PNG embree TBB::tbb OpenEXR::OpenEXR assimp::assimp)
target_compile_definitions(eyeray PUBLIC EYERAY_VERSION="${PROJECT_VERSION}")
# Position-independent, so that the Python extension can link it.
set_target_properties(eyeray PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---- the command-line program -------------------------------------------------------------
add_executable(eyeray_cli apps/eyeray/main.cpp)
set_target_properties(eyeray_cli PROPERTIES OUTPUT_NAME eyeray)
target_link_libraries(eyeray_cli PRIVATE eyeray CLI11::CLI11)

# ---- tests ---------------------------------------------------------------------------------
if(EYERAY_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(EYERAY_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(EYERAY_BUILD_PYTHON)
  add_subdirectory(python)
endif()
