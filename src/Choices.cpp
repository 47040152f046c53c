// Choices.cpp: names and parsers of the enums in Choices.h.
#include "transformable/Choices.h"

#include <stdexcept>

namespace transformable {

namespace {

[[noreturn]] void refuse(const char* names, const std::string& name) {
    throw std::invalid_argument(std::string("must be ") + names + ", got \"" + name + "\"");
}

}  // namespace

const char* toString(VolumeMode m) { return m == VolumeMode::BoundingBox ? "bbox" : "exact"; }
const char* toString(SiteKind s) { return s == SiteKind::Segment ? "segment" : "point"; }
const char* toString(WeightProfile p) { return p == WeightProfile::Design ? "design" : "paper"; }
const char* toString(SegmentMethod m) { return m == SegmentMethod::Naive ? "naive" : "sa"; }
const char* toString(RefinePreset p) {
    switch (p) {
        case RefinePreset::Icm: return "icm";
        case RefinePreset::Fit: return "fit";
        case RefinePreset::Place: return "place";
        case RefinePreset::None: break;
    }
    return "none";
}

VolumeMode parseVolumeMode(const std::string& name) {
    if (name == "exact") return VolumeMode::Exact;
    if (name == "bbox") return VolumeMode::BoundingBox;
    refuse("\"exact\" or \"bbox\"", name);
}

SiteKind parseSiteKind(const std::string& name) {
    if (name == "point") return SiteKind::Point;
    if (name == "segment") return SiteKind::Segment;
    refuse("\"point\" or \"segment\"", name);
}

WeightProfile parseWeightProfile(const std::string& name) {
    if (name == "paper") return WeightProfile::Paper;
    if (name == "design") return WeightProfile::Design;
    refuse("\"paper\" or \"design\"", name);
}

RefinePreset parseRefinePreset(const std::string& name) {
    if (name == "none") return RefinePreset::None;
    if (name == "icm") return RefinePreset::Icm;
    if (name == "fit") return RefinePreset::Fit;
    if (name == "place") return RefinePreset::Place;
    refuse("\"icm\", \"fit\", \"place\" or \"none\"", name);
}

SegmentMethod parseSegmentMethod(const std::string& name) {
    if (name == "sa") return SegmentMethod::Annealing;
    if (name == "naive") return SegmentMethod::Naive;
    refuse("\"sa\" or \"naive\"", name);
}

}  // namespace transformable
