# libFuzzer targets for the readers of hostile text: scene JSON, skeleton JSON and BVH.
# A project of its own, built with clang (tools/fuzz.sh): only the reader sources are
# compiled, with -fsanitize=fuzzer-no-link,address,undefined.
cmake_minimum_required(VERSION 3.16)
project(transformable_fuzz LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(assimp CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(glm CONFIG REQUIRED)

set(root ${CMAKE_CURRENT_SOURCE_DIR}/..)
set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
add_library(fuzz_readers STATIC
  ${root}/src/JsonUtil.cpp ${root}/src/Scene.cpp ${root}/src/Choices.cpp ${root}/src/Mesh.cpp ${root}/src/Skeleton.cpp
  ${root}/src/io/MeshIO.cpp ${root}/src/io/SkeletonIO.cpp ${root}/src/io/SceneIO.cpp)
target_include_directories(fuzz_readers PUBLIC ${root}/include ${root}/src)
target_compile_options(fuzz_readers PUBLIC -O1 -g ${sanitizers} -fsanitize=fuzzer-no-link -Wall -Wextra)
target_link_libraries(fuzz_readers PUBLIC glm::glm nlohmann_json::nlohmann_json assimp::assimp)

foreach(target scene_json skeleton_json bvh)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE fuzz_readers)
  target_link_options(fuzz_${target} PRIVATE ${sanitizers} -fsanitize=fuzzer)
endforeach()
