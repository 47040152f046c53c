// Choices.cpp: names and parsers of the enums in Choices.h.
#include "transformable/Choices.h"

#include <stdexcept>

namespace transformable {

namespace {

// Each choice's names, once: toString, the parser and its message all read these tables
// (in the order the message lists them).
template <typename E>
struct Named {
    const char* name;
    E value;
};

constexpr Named<VolumeMode> kVolumeModes[] = {{"exact", VolumeMode::Exact}, {"bbox", VolumeMode::BoundingBox}};
constexpr Named<SiteKind> kSiteKinds[] = {{"point", SiteKind::Point}, {"segment", SiteKind::Segment}};
constexpr Named<WeightProfile> kWeightProfiles[] = {{"paper", WeightProfile::Paper}, {"design", WeightProfile::Design}};
constexpr Named<RefinePreset> kRefinePresets[] = {
    {"icm", RefinePreset::Icm}, {"fit", RefinePreset::Fit}, {"place", RefinePreset::Place}, {"none", RefinePreset::None}};
constexpr Named<SegmentMethod> kSegmentMethods[] = {{"sa", SegmentMethod::Annealing}, {"naive", SegmentMethod::Naive}};

template <typename E, size_t N>
const char* nameOf(const Named<E> (&table)[N], E value) {
    for (const Named<E>& n : table)
        if (n.value == value) return n.name;
    return table[0].name;
}

// The value named `name`; else invalid_argument `must be "a", "b" or "c", got "x"`.
template <typename E, size_t N>
E parseNamed(const Named<E> (&table)[N], const std::string& name) {
    for (const Named<E>& n : table)
        if (name == n.name) return n.value;
    std::string names;
    for (size_t i = 0; i < N; ++i) names += std::string(i == 0 ? "" : i + 1 == N ? " or " : ", ") + "\"" + table[i].name + "\"";
    throw std::invalid_argument("must be " + names + ", got \"" + name + "\"");
}

}  // namespace

const char* toString(VolumeMode m) { return nameOf(kVolumeModes, m); }
const char* toString(SiteKind s) { return nameOf(kSiteKinds, s); }
const char* toString(WeightProfile p) { return nameOf(kWeightProfiles, p); }
const char* toString(RefinePreset p) { return nameOf(kRefinePresets, p); }
const char* toString(SegmentMethod m) { return nameOf(kSegmentMethods, m); }

VolumeMode parseVolumeMode(const std::string& name) { return parseNamed(kVolumeModes, name); }
SiteKind parseSiteKind(const std::string& name) { return parseNamed(kSiteKinds, name); }
WeightProfile parseWeightProfile(const std::string& name) { return parseNamed(kWeightProfiles, name); }
RefinePreset parseRefinePreset(const std::string& name) { return parseNamed(kRefinePresets, name); }
SegmentMethod parseSegmentMethod(const std::string& name) { return parseNamed(kSegmentMethods, name); }

}  // namespace transformable
