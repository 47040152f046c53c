# Google Benchmark programs. Build: cmake --build build --target benchmarks; run the
# binaries in build/benchmarks/. OpenVDB's own CSG tools appear here only as the peer.
function(transformable_benchmark name)
  add_executable(${name} ${name}.cpp)
  target_compile_options(${name} PRIVATE ${TRANSFORMABLE_WARNINGS} ${TRANSFORMABLE_ARCH_FLAGS})
  target_compile_definitions(${name} PRIVATE TRANSFORMABLE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_link_libraries(${name} PRIVATE transformable_lib benchmark::benchmark ${ARGN})
endfunction()

transformable_benchmark(bench_volume OpenVDB::openvdb)
transformable_benchmark(bench_segment)
transformable_benchmark(bench_refine)

# The peers FCL (collision queries) and OMPL (planning), for these benchmarks only.
find_package(fcl CONFIG REQUIRED)
find_package(ompl CONFIG REQUIRED)
transformable_benchmark(bench_collision fcl)
transformable_benchmark(bench_planner ${OMPL_LIBRARIES})
target_include_directories(bench_planner SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})

# The paper's experiments as one command (not a Google Benchmark): build/benchmarks/paper_tables
add_executable(paper_tables paper_tables.cpp)
target_compile_options(paper_tables PRIVATE ${TRANSFORMABLE_WARNINGS} ${TRANSFORMABLE_ARCH_FLAGS})
target_compile_definitions(paper_tables PRIVATE TRANSFORMABLE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(paper_tables PRIVATE transformable_lib)
