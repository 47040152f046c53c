// ExtractParts.h: the parts of a segmentation as surfaces and signed distance fields.
//
// In: the source solid, its labeling and the sites that made it (Objective::sites). Out:
// per part, a narrow-band signed distance field in source coordinates (negative inside):
// the solid's distance (rebuilt by OpenVDB from the voxel occupancies) intersected with the
// part's Voronoi cell (exact bisector planes for point sites) pulled back by kerf/2 from
// each cut; and a closed triangle mesh of each part at its zero level. Neighbouring parts
// are a kerf apart and do not touch in the source pose (docs/design.md decision 8); the outer
// surface stays where the source's is. A part whose cut surface would be empty (thinner than
// the kerf everywhere, or voxels the solid's surface passes by) is meshed as its voxels' cubes,
// touching its neighbours, so that only a part without voxels has an empty mesh.
#pragma once

#include "transformable/Mesh.h"
#include "transformable/Volume.h"
#include "transformable/Voxelize.h"

#include <memory>
#include <string>
#include <vector>

namespace transformable {

struct PartFields;  // opaque: OpenVDB grids, kept out of this header

struct PartExtraction {
    std::shared_ptr<const PartFields> fields;  // one signed distance grid per part
    std::vector<TriangleMesh> meshes;          // one mesh per part (may be empty for an empty part)
};

struct ExtractOptions {
    double kerfVoxels = 1.0;  // gap between neighbouring parts, in voxels
    int bandVoxels = 3;       // half width of the distance fields' narrow band
};

PartExtraction extractParts(const Solid& source, const Labeling& labeling, const ExtractOptions& options = {});
// For a Voronoi labeling, the sites that made it (Objective::sites): the cuts are then the
// exact bisector planes of the sites, pulled back by kerf/2, instead of the label mask's
// voxel faces. The same parts, with flat cuts.
PartExtraction extractParts(const Solid& source, const Labeling& labeling, const std::vector<Site>* sites,
                            const ExtractOptions& options = {});

// A solid as OpenVDB grids: a narrow-band level set (rebuilt from the occupancies) and an
// interior mask (voxels at least half inside), pruned so that uniform regions become tiles.
struct SolidGridStats {
    size_t levelSetActiveVoxels = 0;  // narrow band
    size_t interiorActiveVoxels = 0;  // tiles included (activeVoxelCount)
    size_t interiorLeafVoxels = 0;    // leaf voxels only
    size_t interiorTiles = 0;         // active tiles of the mask
};
SolidGridStats solidGridStats(const Solid& solid);

// The surface every part is cut from: the zero level of the solid's distance (as above),
// a closed mesh, outward and counter-clockwise; empty for an empty solid.
TriangleMesh solidSurface(const Solid& solid);

namespace io {
// Writes a solid's level set ("<name>_level_set") and interior mask ("<name>_interior").
void writeSolidVdb(const std::string& path, const Solid& solid, const std::string& name,
                   const std::vector<std::pair<std::string, std::string>>& metadata);

// Writes one grid per part, named by `names`, with `metadata` (key -> value) on the file.
void writePartsVdb(const std::string& path, const PartExtraction& parts, const std::vector<std::string>& names,
                   const std::vector<std::pair<std::string, std::string>>& metadata);
}  // namespace io

}  // namespace transformable
