// Mix.h (internal): splitmix64's finalizer, the one bit mixer for values derived from a
// seed (the redesign seeds, the placement variants' draws): the same on every machine.
#pragma once

#include <cstdint>

namespace transformable::internal {

constexpr uint64_t kGolden64 = 0x9E3779B97F4A7C15ull;  // 2^64 / the golden ratio

inline uint64_t mix64(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

}  // namespace transformable::internal
