// Choices.h: the named choices of a scene and of the command line, as enums. Each has its
// name (toString, the word scene.json and the flags use) and a parser, so that a choice is
// parsed once, where it is read, and passed on typed.
#pragma once

#include <string>

namespace transformable {

enum class VolumeMode { Exact, BoundingBox };      // "exact" (voxels) or "bbox" (the paper's boxes)
enum class SiteKind { Point, Segment };             // Voronoi sites: "point" (bone centres) or "segment"
enum class WeightProfile { Paper, Design };         // "paper" or "design" (docs/design.md 6b)
enum class RefinePreset { None, Icm, Fit, Place };  // the second level: "none", "icm", "fit" or "place" (Refine.h)
enum class SegmentMethod { Annealing, Naive };      // "sa" (simulated annealing) or "naive" (paper 5.2)

const char* toString(VolumeMode m);
const char* toString(SiteKind s);
const char* toString(WeightProfile p);
const char* toString(RefinePreset p);
const char* toString(SegmentMethod m);

// Each throws std::invalid_argument, e.g. `must be "exact" or "bbox", got "box"`.
VolumeMode parseVolumeMode(const std::string& name);
SiteKind parseSiteKind(const std::string& name);
WeightProfile parseWeightProfile(const std::string& name);
RefinePreset parseRefinePreset(const std::string& name);
SegmentMethod parseSegmentMethod(const std::string& name);

}  // namespace transformable
