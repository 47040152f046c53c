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
