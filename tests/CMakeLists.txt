# Tests: GoogleTest, one executable per file; OpenCV serves as an independent reference for
# projection and ellipse fitting.
find_package(GTest REQUIRED)
find_package(TBB REQUIRED)
find_path(OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(OPENCV_CORE opencv_core REQUIRED)
find_library(OPENCV_IMGPROC opencv_imgproc REQUIRED)
find_library(OPENCV_CALIB3D opencv_calib3d REQUIRED)
include(GoogleTest)

function(eyeray_test name)
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} SYSTEM PRIVATE ${OPENCV_INCLUDE_DIR})
  target_link_libraries(${name} PRIVATE eyeray GTest::gtest_main TBB::tbb
    ${OPENCV_CORE} ${OPENCV_IMGPROC} ${OPENCV_CALIB3D})
  target_compile_definitions(${name} PRIVATE
    EYERAY_CLI="$<TARGET_FILE:eyeray_cli>"
    EYERAY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(${name} eyeray_cli)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

eyeray_test(test_sphere_paths)
eyeray_test(test_ellipse)
eyeray_test(test_camera)
eyeray_test(test_eye)
eyeray_test(test_ground_truth)
eyeray_test(test_scene)
eyeray_test(test_scene_defaults)
eyeray_test(test_scene_ranges)
eyeray_test(test_cli)
eyeray_test(test_io)
eyeray_test(test_render_consistency)
eyeray_test(test_sampling)
eyeray_test(test_sphere_overlaps)
eyeray_test(test_cornea_lighting)
eyeray_test(test_iris_texture)
eyeray_test(test_frontal_texture)
eyeray_test(test_iris_relief)
eyeray_test(test_render)
eyeray_test(test_fundus)
eyeray_test(test_materials)
eyeray_test(test_subsurface)
eyeray_test(test_conjunctiva)
find_package(PNG REQUIRED)
target_link_libraries(test_io PRIVATE PNG::PNG)
eyeray_test(test_eyelids)
eyeray_test(test_face)
eyeray_test(test_eyelashes)
eyeray_test(test_eyelash_growth)
eyeray_test(test_tear_meniscus)
eyeray_test(test_mesh_import)
eyeray_test(test_skin_detail)
eyeray_test(test_two_eyes)
eyeray_test(test_head)
eyeray_test(test_sensor)
eyeray_test(test_sensor_optics)
eyeray_test(test_render_job)
eyeray_test(test_render_memory)
eyeray_test(test_motion)
eyeray_test(test_dataset)
eyeray_test(test_etsimul)
eyeray_test(test_docs)

# The cluster recipe: examples/datasets/parallel-hosts.sh with 3 GNU parallel workers, into one
# shared directory and into three merged, against one run (docs/datasets.md).
add_test(NAME DatasetParallel.ThreeWorkersMatchOneRun
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/dataset_parallel.sh $<TARGET_FILE:eyeray_cli> ${PROJECT_SOURCE_DIR})
# And on a real Slurm: a single-node cluster started by the test, a 3-task job array of
# examples/datasets/slurm-array.sh, against one run.
add_test(NAME DatasetSlurm.JobArrayMatchesOneRun
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/dataset_slurm.sh $<TARGET_FILE:eyeray_cli> ${PROJECT_SOURCE_DIR})
set_tests_properties(DatasetSlurm.JobArrayMatchesOneRun PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)

# The modules' layering, against the compiler (tests/layering/check_layering.sh).
get_target_property(EYERAY_EIGEN_INCLUDE Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
add_test(NAME Layering.ModulesSeeOnlyTheModulesBelow
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layering.sh ${CMAKE_CXX_COMPILER}
                 ${EYERAY_MODULE_VIEWS} ${PROJECT_SOURCE_DIR}/include -I${EYERAY_EIGEN_INCLUDE})
