cmake_minimum_required(VERSION 3.16)
project(transformable VERSION 0.1.0 LANGUAGES CXX)

option(TRANSFORMABLE_NATIVE "Build with -march=native" OFF)
option(TRANSFORMABLE_BUILD_TESTS "Build the tests" ON)
option(TRANSFORMABLE_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(TRANSFORMABLE_WEB "Build the web viewer and its tests (needs node and npm)" ON)
option(TRANSFORMABLE_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Debian packages only (tools/deps.sh installs them). Config packages first; OpenVDB
# through Debian's Find module, which needs Boost iostreams.
find_package(TBB CONFIG REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)
find_package(embree 3 CONFIG REQUIRED)
find_package(assimp CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(PNG REQUIRED)
find_package(Boost REQUIRED COMPONENTS iostreams)
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
find_package(OpenVDB REQUIRED)

configure_file(src/Version.h.in ${CMAKE_BINARY_DIR}/generated/transformable/Version.h @ONLY)
# The commit, read at every build (a configure-time read goes stale after incremental builds).
set(TRANSFORMABLE_GIT_COMMIT_CPP ${CMAKE_BINARY_DIR}/generated/GitCommit.cpp)
add_custom_target(transformable_git_commit
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${TRANSFORMABLE_GIT_COMMIT_CPP} -P ${CMAKE_SOURCE_DIR}/cmake/GitCommit.cmake
  BYPRODUCTS ${TRANSFORMABLE_GIT_COMMIT_CPP}
  COMMENT "Reading the git commit")
set_source_files_properties(${TRANSFORMABLE_GIT_COMMIT_CPP} PROPERTIES GENERATED TRUE)

set(TRANSFORMABLE_WARNINGS -Wall -Wextra)
if(TRANSFORMABLE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
set(TRANSFORMABLE_ARCH_FLAGS "")
if(TRANSFORMABLE_NATIVE)
  set(TRANSFORMABLE_ARCH_FLAGS -march=native)
endif()

add_library(transformable_lib STATIC
  ${TRANSFORMABLE_GIT_COMMIT_CPP}
  src/JsonUtil.cpp
  src/Scene.cpp
  src/Mesh.cpp
  src/Skeleton.cpp
  src/Prepare.cpp
  src/Voxelize.cpp
  src/Fidelity.cpp
  src/Choices.cpp
  src/Volume.cpp
  src/BoneTransform.cpp
  src/Objective.cpp
  src/Incremental.cpp
  src/Segment.cpp
  src/DistanceTransform.cpp
  src/TargetField.cpp
  src/Refine.cpp
  src/Quality.cpp
  src/ExtractParts.cpp
  src/Kinematics.cpp
  src/PlanOrder.cpp
  src/Collision.cpp
  src/Disassemble.cpp
  src/PlanMotion.cpp
  src/Animate.cpp
  src/CheckAnimation.cpp
  src/Pipeline.cpp
  src/Render.cpp
  src/Pictures.cpp
  src/io/MeshIO.cpp
  src/io/SkeletonIO.cpp
  src/io/SceneIO.cpp
  src/io/GltfIO.cpp
  src/io/ImageIO.cpp
  src/io/ViewerIO.cpp
  src/io/DesignFolder.cpp
)
set_target_properties(transformable_lib PROPERTIES OUTPUT_NAME transformable)
# The web viewer: web/ builds its template with npm; the library embeds it (io/ViewerIO.h).
if(TRANSFORMABLE_WEB)
  add_subdirectory(web)
endif()
if(TRANSFORMABLE_VIEWER_TEMPLATE)
  set(viewer_cpp ${CMAKE_BINARY_DIR}/generated/viewer_template.cpp)
  add_custom_command(OUTPUT ${viewer_cpp}
    COMMAND ${CMAKE_COMMAND} -DIN=${TRANSFORMABLE_VIEWER_TEMPLATE} -DOUT=${viewer_cpp}
            -DNAME=transformable_viewer_template -P ${CMAKE_SOURCE_DIR}/tools/embed.cmake
    DEPENDS ${TRANSFORMABLE_VIEWER_TEMPLATE} ${CMAKE_SOURCE_DIR}/tools/embed.cmake viewer_template
    COMMENT "Embedding the viewer template" VERBATIM)
  target_sources(transformable_lib PRIVATE ${viewer_cpp})
  add_dependencies(transformable_lib viewer_template)
  target_compile_definitions(transformable_lib PRIVATE TRANSFORMABLE_HAVE_VIEWER=1)
else()
  target_compile_definitions(transformable_lib PRIVATE TRANSFORMABLE_HAVE_VIEWER=0)
endif()
# Lets GCC if-convert float selects in the labeling and probing loops so that they
# vectorize; results are unchanged (no fast-math: IEEE arithmetic is kept). No contraction
# into fused multiply-adds either, so a native build and the AVX2 and baseline clones
# (src/Simd.h) all give the portable build's results.
set_source_files_properties(src/Volume.cpp src/Objective.cpp src/Incremental.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-ffp-contract=off")
add_dependencies(transformable_lib transformable_git_commit)
target_include_directories(transformable_lib PUBLIC
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated>)
target_compile_options(transformable_lib PRIVATE ${TRANSFORMABLE_WARNINGS} ${TRANSFORMABLE_ARCH_FLAGS})
target_link_libraries(transformable_lib
  PUBLIC glm::glm nlohmann_json::nlohmann_json TBB::tbb
  PRIVATE assimp::assimp OpenVDB::openvdb embree TinyGLTF::TinyGLTF OpenEXR::OpenEXR PNG::PNG)

add_executable(transformable src/cli/main.cpp src/cli/Commands.cpp src/cli/RunCommand.cpp src/cli/BatchCommand.cpp src/cli/RenderCommand.cpp)
target_compile_options(transformable PRIVATE ${TRANSFORMABLE_WARNINGS} ${TRANSFORMABLE_ARCH_FLAGS})
target_link_libraries(transformable PRIVATE transformable_lib CLI11::CLI11)

add_executable(make_scenes tools/make_scenes.cpp)
target_compile_options(make_scenes PRIVATE ${TRANSFORMABLE_WARNINGS})
target_link_libraries(make_scenes PRIVATE nlohmann_json::nlohmann_json)

if(TRANSFORMABLE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(TRANSFORMABLE_BUILD_BENCHMARKS)
  find_package(benchmark CONFIG REQUIRED)
  add_subdirectory(benchmarks)
endif()
