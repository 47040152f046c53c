// Simd.h (internal): hot loops are compiled twice, for AVX2 and for the baseline x86-64 ISA,
// and the loader picks the one the CPU runs, so the build stays portable. AVX2 does not
// bring fused multiply-adds, so both versions give bit-identical results.
#pragma once

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__)
#define TRANSFORMABLE_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define TRANSFORMABLE_AVX2_CLONES
#endif
