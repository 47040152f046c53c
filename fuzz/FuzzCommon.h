// What the fuzz targets share: bad input must end in InputError and nothing else; a skeleton
// that was read must survive a round trip through its JSON form.
#pragma once

#include "transformable/Error.h"
#include "transformable/io/SkeletonIO.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

namespace fuzz {

inline std::string text(const uint8_t* data, size_t size) { return std::string(reinterpret_cast<const char*>(data), size); }

[[noreturn]] inline void fail(const char* what, const std::string& detail) {
    std::fprintf(stderr, "fuzz: %s: %s\n", what, detail.c_str());
    std::abort();
}

// The skeleton written as JSON and read back is accepted, with the same joints and bones.
inline void roundTrip(const transformable::Skeleton& s) {
    std::istringstream again(transformable::io::skeletonToJson(s).dump());
    try {
        const auto back = transformable::io::readSkeletonJson(again, "round-trip.json");
        if (back.skeleton.joints.size() != s.joints.size() || back.skeleton.bones.size() != s.bones.size())
            fail("round trip", "joint or bone count changed");
    } catch (const transformable::InputError& e) {
        fail("round trip rejected its own output", e.what());
    }
}

}  // namespace fuzz
