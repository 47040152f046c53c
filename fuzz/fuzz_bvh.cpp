// Fuzzes io::readBvh: any input is a valid skeleton or an InputError, and a valid one
// round-trips through the skeleton JSON.
#include "FuzzCommon.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::istringstream in(fuzz::text(data, size));
    try {
        const transformable::io::SkeletonReadResult r = transformable::io::readBvh(in, "fuzz.bvh");
        fuzz::roundTrip(r.skeleton);
    } catch (const transformable::InputError&) {
    }
    return 0;
}
