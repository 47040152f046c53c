find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# One test file per stage; each test case is its own ctest test.
function(transformable_test name)
  add_executable(${name} ${name}.cpp ${ARGN})
  target_compile_options(${name} PRIVATE ${TRANSFORMABLE_WARNINGS})
  target_compile_definitions(${name} PRIVATE
    TRANSFORMABLE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    TRANSFORMABLE_CLI="$<TARGET_FILE:transformable>"
    TRANSFORMABLE_MAKE_SCENES="$<TARGET_FILE:make_scenes>")
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/src)
  target_link_libraries(${name} PRIVATE transformable_lib GTest::gtest_main)
  add_dependencies(${name} transformable make_scenes)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "unit")
endfunction()

transformable_test(test_mesh)
transformable_test(test_check_animation)
transformable_test(test_skeleton)
transformable_test(test_io)
transformable_test(test_design_folder)
transformable_test(test_scene)
transformable_test(test_prepare)
transformable_test(test_voxelize)
transformable_test(test_fidelity)
transformable_test(test_volume)
transformable_test(test_bone_transform)
transformable_test(test_segment)
transformable_test(test_refine)
transformable_test(test_plan)
transformable_test(test_pipeline)
transformable_test(test_collision)
transformable_test(test_disassemble)
transformable_test(test_plan_motion)
transformable_test(test_batch)
transformable_test(test_openvdb)
target_link_libraries(test_openvdb PRIVATE OpenVDB::openvdb)
transformable_test(test_scenes)
transformable_test(test_cli)

transformable_test(test_render)
find_package(PNG REQUIRED)
target_link_libraries(test_render PRIVATE PNG::PNG)  # writes an interlaced PNG for the reader

transformable_test(test_run)
target_link_libraries(test_run PRIVATE TinyGLTF::TinyGLTF)
target_compile_definitions(test_run PRIVATE TRANSFORMABLE_CMAKE="${CMAKE_COMMAND}")

# The real-asset scenes end to end: `ctest -L assets`.
add_executable(test_assets test_assets.cpp)
target_compile_options(test_assets PRIVATE ${TRANSFORMABLE_WARNINGS})
target_compile_definitions(test_assets PRIVATE
  TRANSFORMABLE_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TRANSFORMABLE_CLI="$<TARGET_FILE:transformable>")
target_link_libraries(test_assets PRIVATE transformable_lib GTest::gtest_main)
add_dependencies(test_assets transformable)
gtest_discover_tests(test_assets DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "assets" TIMEOUT 300)

# The bad-input suite: `ctest -L badinput`.
add_executable(test_badinput test_badinput.cpp)
target_compile_options(test_badinput PRIVATE ${TRANSFORMABLE_WARNINGS})
target_compile_definitions(test_badinput PRIVATE
  TRANSFORMABLE_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TRANSFORMABLE_CLI="$<TARGET_FILE:transformable>")
target_link_libraries(test_badinput PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json)
add_dependencies(test_badinput transformable)
gtest_discover_tests(test_badinput DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "badinput")

# The outputs of the six scenes made by the web tests' fixture (web/CMakeLists.txt).
if(TARGET viewer_template)
  add_executable(test_outputs test_outputs.cpp)
  target_compile_options(test_outputs PRIVATE ${TRANSFORMABLE_WARNINGS})
  target_compile_definitions(test_outputs PRIVATE TRANSFORMABLE_WEB_OUT="${CMAKE_BINARY_DIR}/web/out")
  target_link_libraries(test_outputs PRIVATE transformable_lib GTest::gtest_main)
  gtest_discover_tests(test_outputs DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS "web" FIXTURES_REQUIRED web_outputs TIMEOUT 120)
endif()

# tools/slurm on a real Slurm, a throwaway one-node cluster on localhost: `ctest -L cluster`.
# Needs root and Debian's slurm-wlm, munge and jq (tools/deps.sh); skipped (77) without them.
add_test(NAME slurm_cluster
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster/test_slurm.sh $<TARGET_FILE:transformable> ${CMAKE_SOURCE_DIR})
set_tests_properties(slurm_cluster PROPERTIES LABELS "cluster" TIMEOUT 600 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
