// Pictures.h: the preview and contact-sheet pictures of a design, drawn by the renderer.
//
// In: the part meshes (source coordinates) with their colours, the part poses (the source
// pose, the transformed pose, or the animation's keyframes) and optionally the target model.
// Out: 8-bit sRGB images: `previewPicture` puts the coloured source parts, the transformed
// model and the target model (grey) side by side, each panel framed on its model from the
// same direction and labelled; `framesPicture` is a contact sheet of evenly spaced moments of
// the animation, all framed alike (on the bounds of every moment) and labelled with the time.
// Preconditions: at least one part; poses hold one transform per part.
#pragma once

#include "transformable/Geometry.h"
#include "transformable/Mesh.h"
#include "transformable/Quality.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace transformable {

struct Image {
    int width = 0, height = 0;
    std::vector<uint8_t> rgb;  // 3 bytes per pixel, rows from the top, sRGB
};

struct PicturesOptions {
    int panelWidth = 420;              // pixels per panel
    int panelHeight = 420;             // pixels per panel
    int samplesPerAxis = 3;            // n x n samples per pixel
    Vec3 viewDir{-0.55, -0.45, -0.70}; // from the camera toward the model (a three-quarter view from above)
    Vec3 up{0.0, 1.0, 0.0};            // the world direction that appears upward
    int frames = 8;                    // moments on the contact sheet
    int columns = 4;                   // contact-sheet columns
};

struct PictureParts {
    std::vector<TriangleMesh> meshes;                // source coordinates
    std::vector<std::array<float, 3>> colours;       // linear RGB, one per part
};

// The default options for a source whose up axis is `up` ("y" or "z"): the same
// three-quarter view from above, turned with the source.
PicturesOptions picturesOptionsFor(const std::string& up);

// Each part as a render item in `poses` (id i + 1 for part i), and the box around the parts
// in every one of `keyframes` (one camera for a whole animation).
struct RenderItem;
std::vector<RenderItem> posedItems(const PictureParts& parts, const std::vector<RigidTransform>& poses);
Box3 animationBounds(const PictureParts& parts, const std::vector<std::vector<RigidTransform>>& keyframes);

Image previewPicture(const PictureParts& parts, const std::vector<RigidTransform>& transformed,
                     const TriangleMesh* target, const PicturesOptions& options = {});

// `times`, `poses` and `pivots` as in CheckAnimation.h's sampleAnimation.
Image framesPicture(const PictureParts& parts, const std::vector<double>& times,
                    const std::vector<std::vector<RigidTransform>>& poses, const std::vector<Vec3>& pivots,
                    const PicturesOptions& options = {});

// The silhouette views of a design against its target (Quality.h) side by side: front,
// side and top, each labelled with its IoU, each pixel drawn `scale` x `scale` (0: the
// largest view about 360 pixels across) below a label band, over a legend: grey where the
// model and the target both show, red the model alone, blue the target alone.
Image silhouettePicture(const SilhouetteViews& views, int scale = 0);
constexpr std::array<uint8_t, 3> kSilhouetteBoth{90, 90, 90}, kSilhouetteModel{230, 40, 40},
    kSilhouetteTarget{60, 120, 230};
constexpr int kSilhouetteLegendHeight = 26;  // the legend's rows at the bottom of the picture

// Building blocks, also used by the CLI and tests.
struct RenderResult;
Image toImage(const RenderResult& r);  // the shaded colour over white, sRGB-encoded
// Draws `text` (printable ASCII; lower case is drawn as upper case) with its top-left corner
// at (x, y), in a 5x7 pixel font magnified `scale` times; clipped to the image.
void drawText(Image& image, int x, int y, const std::string& text, int scale, std::array<uint8_t, 3> colour);
int textWidth(const std::string& text, int scale);
// Places `images` on a grid with `columns` columns and a `gap`-pixel white border.
Image tile(const std::vector<Image>& images, int columns, int gap);

}  // namespace transformable
