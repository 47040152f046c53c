// io/ImageIO.h: pictures as PNG (libpng) and part masks as OpenEXR with Cryptomatte.
//
// PNG: 8-bit RGB, with provenance as tEXt chunks. Masks: one scanline OpenEXR file (ZIP)
// holding R, G, B, A (the shaded picture, alpha = coverage), `partId` (UINT: 0 background,
// i + 1 for part i), `Z` (camera depth, kBackgroundDepth where nothing is hit), `N.x N.y N.z`
// (world normal) and the Cryptomatte layers CryptoObject00..02 (ranks 0..5: an ID as the
// float32 conversion of the MurmurHash3_32 of the part name, and its coverage), with the
// `cryptomatte/<key>/{name,hash,conversion,manifest}` header attributes per the Cryptomatte
// specification 1.1, the camera (worldToCamera, worldToNDC) and provenance strings.
// Readers throw InputError naming the file.
#pragma once

#include "transformable/Pictures.h"
#include "transformable/Render.h"

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace transformable::io {

void writePng(const std::string& path, const Image& image, const std::map<std::string, std::string>& text = {});
Image readPng(const std::string& path);

// `names[i]` is the part of id i + 1.
void writeMasksExr(const std::string& path, const RenderResult& masks, const std::vector<std::string>& names,
                   const Camera& camera, const std::map<std::string, std::string>& metadata);

struct MasksExr {
    int width = 0, height = 0;
    std::vector<uint32_t> partId;                  // [pixel]
    std::vector<float> depth;                      // [pixel] Z
    std::vector<std::vector<float>> crypto;        // [channel][pixel]: CryptoObject00.R .. CryptoObject02.A
    std::map<std::string, std::string> strings;    // every string attribute of the header
    std::vector<std::string> channels;             // every channel name
    Camera camera;                                 // from worldToCamera and transformable/fov_y_deg
};
MasksExr readMasksExr(const std::string& path);

// MurmurHash3_x86_32 of `bytes`.
uint32_t murmurHash3(const std::string& bytes, uint32_t seed = 0);
// Cryptomatte's uint32_to_float32: the hash's bits with the exponent clamped to [1, 254].
float cryptomatteId(const std::string& name);
// The eight hex digits of that float's bits, as the manifest writes them.
std::string cryptomatteHex(const std::string& name);

}  // namespace transformable::io
