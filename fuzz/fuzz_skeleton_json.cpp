// Fuzzes io::readSkeletonJson: any input is a valid skeleton or an InputError, and a valid one
// round-trips and simplifies.
#include "FuzzCommon.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::istringstream in(fuzz::text(data, size));
    try {
        transformable::io::SkeletonReadResult r = transformable::io::readSkeletonJson(in, "fuzz.json");
        fuzz::roundTrip(r.skeleton);
        transformable::simplify(r.skeleton, 3);
    } catch (const transformable::InputError&) {
    }
    return 0;
}
