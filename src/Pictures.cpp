#include "transformable/Pictures.h"

#include "transformable/CheckAnimation.h"
#include "transformable/Render.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>
#include <utility>

namespace transformable {

namespace {

// A 5x7 pixel font: seven rows of five columns per glyph, '#' for ink.
struct Glyph {
    const char* rows[7];
};
const std::map<char, Glyph>& font() {
    static const std::map<char, Glyph> glyphs = {
    {'A', {".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"}},
    {'B', {"####.", "#...#", "#...#", "####.", "#...#", "#...#", "####."}},
    {'C', {".###.", "#...#", "#....", "#....", "#....", "#...#", ".###."}},
    {'D', {"####.", "#...#", "#...#", "#...#", "#...#", "#...#", "####."}},
    {'E', {"#####", "#....", "#....", "####.", "#....", "#....", "#####"}},
    {'F', {"#####", "#....", "#....", "####.", "#....", "#....", "#...."}},
    {'G', {".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####"}},
    {'H', {"#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"}},
    {'I', {".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."}},
    {'J', {"..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."}},
    {'K', {"#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#"}},
    {'L', {"#....", "#....", "#....", "#....", "#....", "#....", "#####"}},
    {'M', {"#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#"}},
    {'N', {"#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#"}},
    {'O', {".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."}},
    {'P', {"####.", "#...#", "#...#", "####.", "#....", "#....", "#...."}},
    {'Q', {".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#"}},
    {'R', {"####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"}},
    {'S', {".####", "#....", "#....", ".###.", "....#", "....#", "####."}},
    {'T', {"#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."}},
    {'U', {"#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."}},
    {'V', {"#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#.."}},
    {'W', {"#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#."}},
    {'X', {"#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#"}},
    {'Y', {"#...#", "#...#", ".#.#.", "..#..", "..#..", "..#..", "..#.."}},
    {'Z', {"#####", "....#", "...#.", "..#..", ".#...", "#....", "#####"}},
    {'0', {".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."}},
    {'1', {"..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."}},
    {'2', {".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"}},
    {'3', {"#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."}},
    {'4', {"...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."}},
    {'5', {"#####", "#....", "####.", "....#", "....#", "#...#", ".###."}},
    {'6', {"..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."}},
    {'7', {"#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."}},
    {'8', {".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."}},
    {'9', {".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."}},
    {'.', {".....", ".....", ".....", ".....", ".....", ".##..", ".##.."}},
    {'=', {".....", ".....", "#####", ".....", "#####", ".....", "....."}},
    {'-', {".....", ".....", ".....", "#####", ".....", ".....", "....."}},
    {':', {".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."}},
    {'/', {".....", "....#", "...#.", "..#..", ".#...", "#....", "....."}},
    {'(', {"...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."}},
    {')', {".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."}},
    {'_', {".....", ".....", ".....", ".....", ".....", ".....", "#####"}},
    {',', {".....", ".....", ".....", ".....", ".##..", "..#..", ".#..."}},
    {'%', {"##...", "##..#", "...#.", "..#..", ".#...", "#..##", "...##"}},
    {'+', {".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."}},
    {'?', {".###.", "#...#", "....#", "...#.", "..#..", ".....", "..#.."}},
    };
    return glyphs;
}

constexpr int kGlyphW = 5, kGlyphH = 7, kAdvance = 6;

uint8_t toSrgb8(float linear) {
    const double c = std::clamp(double(linear), 0.0, 1.0);
    const double s = c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055;
    return uint8_t(std::lround(s * 255.0));
}

Image blank(int w, int h) {
    Image im;
    im.width = w;
    im.height = h;
    im.rgb.assign(size_t(w) * size_t(h) * 3, 255);
    return im;
}

// Renders posed parts framed on `frame` (or on their own bounds when empty) into an image.
Image panel(const std::vector<RenderItem>& items, const Box3& frame, const PicturesOptions& o) {
    const Camera cam = frameBox(frame.empty() ? itemBounds(items) : frame, o.panelWidth, o.panelHeight, o.viewDir, 30.0, o.up);
    RenderOptions ro;
    ro.samplesPerAxis = o.samplesPerAxis;
    ro.maxRanks = 1;
    return toImage(render(items, cam, ro));
}

void label(Image& im, const std::string& text) {
    const int scale = std::max(2, im.width / 160);
    drawText(im, (im.width - textWidth(text, scale)) / 2, 8, text, scale, {{40, 40, 40}});
}

}  // namespace

std::vector<RenderItem> posedItems(const PictureParts& parts, const std::vector<RigidTransform>& poses) {
    if (poses.size() != parts.meshes.size() || parts.colours.size() != parts.meshes.size())
        throw std::invalid_argument("pictures: one pose and one colour per part expected");
    std::vector<RenderItem> items;
    for (size_t i = 0; i < parts.meshes.size(); ++i) {
        RenderItem it;
        it.mesh = &parts.meshes[i];
        it.pose = poses[i];
        it.colour = parts.colours[i];
        it.id = uint32_t(i + 1);
        items.push_back(it);
    }
    return items;
}

Box3 animationBounds(const PictureParts& parts, const std::vector<std::vector<RigidTransform>>& keyframes) {
    Box3 frame;
    for (const auto& pose : keyframes) {
        const Box3 b = itemBounds(posedItems(parts, pose));
        frame.extend(b.min);
        frame.extend(b.max);
    }
    return frame;
}

PicturesOptions picturesOptionsFor(const std::string& up) {
    PicturesOptions o;
    if (up == "z") {  // the Y-up view turned back by glTF's (x, y, z) -> (x, z, -y)
        o.viewDir = Vec3(o.viewDir.x, -o.viewDir.z, o.viewDir.y);
        o.up = Vec3(0.0, 0.0, 1.0);
    }
    return o;
}

Image toImage(const RenderResult& r) {
    Image im = blank(r.width, r.height);
    for (size_t p = 0; p < size_t(r.width) * size_t(r.height); ++p)  // premultiplied colour over white
        for (int k = 0; k < 3; ++k) im.rgb[3 * p + size_t(k)] = toSrgb8(r.rgba[4 * p + size_t(k)] + (1.0f - r.rgba[4 * p + 3]));
    return im;
}

int textWidth(const std::string& text, int scale) {
    return text.empty() ? 0 : (int(text.size()) * kAdvance - (kAdvance - kGlyphW)) * scale;
}

void drawText(Image& image, int x, int y, const std::string& text, int scale, std::array<uint8_t, 3> colour) {
    const auto& glyphs = font();
    for (size_t c = 0; c < text.size(); ++c) {
        const char ch = char(std::toupper(static_cast<unsigned char>(text[c])));
        if (ch == ' ') continue;
        auto it = glyphs.find(ch);
        if (it == glyphs.end()) it = glyphs.find('?');
        for (int gy = 0; gy < kGlyphH; ++gy)
            for (int gx = 0; gx < kGlyphW; ++gx) {
                if (it->second.rows[gy][gx] != '#') continue;
                for (int sy = 0; sy < scale; ++sy)
                    for (int sx = 0; sx < scale; ++sx) {
                        const int px = x + (int(c) * kAdvance + gx) * scale + sx, py = y + gy * scale + sy;
                        if (px < 0 || py < 0 || px >= image.width || py >= image.height) continue;
                        const size_t p = 3 * (size_t(py) * size_t(image.width) + size_t(px));
                        for (int k = 0; k < 3; ++k) image.rgb[p + size_t(k)] = colour[size_t(k)];
                    }
            }
    }
}

Image tile(const std::vector<Image>& images, int columns, int gap) {
    if (images.empty() || columns <= 0) throw std::invalid_argument("tile: no images");
    int cw = 0, ch = 0;
    for (const Image& im : images) cw = std::max(cw, im.width), ch = std::max(ch, im.height);
    const int rows = (int(images.size()) + columns - 1) / columns;
    const int cols = std::min(columns, int(images.size()));
    Image out = blank(cols * cw + (cols + 1) * gap, rows * ch + (rows + 1) * gap);
    for (size_t i = 0; i < images.size(); ++i) {
        const int ox = gap + int(i % size_t(columns)) * (cw + gap), oy = gap + int(i / size_t(columns)) * (ch + gap);
        const Image& im = images[i];
        for (int y = 0; y < im.height; ++y)
            std::copy_n(&im.rgb[3 * size_t(y) * size_t(im.width)], 3 * size_t(im.width),
                        &out.rgb[3 * (size_t(oy + y) * size_t(out.width) + size_t(ox))]);
    }
    return out;
}

Image previewPicture(const PictureParts& parts, const std::vector<RigidTransform>& transformed,
                     const TriangleMesh* target, const PicturesOptions& o) {
    std::vector<Image> panels;
    const std::vector<RigidTransform> rest(parts.meshes.size());
    panels.push_back(panel(posedItems(parts, rest), Box3{}, o));
    label(panels.back(), "source");
    panels.push_back(panel(posedItems(parts, transformed), Box3{}, o));
    label(panels.back(), "transformed");
    if (target && !target->triangles.empty()) {
        RenderItem it;
        it.mesh = target;
        it.colour = {{0.62f, 0.62f, 0.62f}};
        panels.push_back(panel({it}, Box3{}, o));
        label(panels.back(), "target");
    }
    return tile(panels, int(panels.size()), 6);
}

Image silhouettePicture(const SilhouetteViews& views, int scale) {
    const SilhouetteView* all[3] = {&views.front, &views.side, &views.top};
    const char* names[3] = {"front", "side", "top"};
    int largest = 1;
    for (const SilhouetteView* v : all) largest = std::max({largest, v->width, v->height});
    if (scale <= 0) scale = std::max(1, 360 / largest);
    constexpr int kBand = 30;  // the label band above each view
    std::vector<Image> panels;
    for (int a = 0; a < 3; ++a) {
        const SilhouetteView& v = *all[a];
        if (v.pixel.size() != size_t(v.width) * size_t(v.height)) throw std::invalid_argument("silhouettePicture: a view's pixels do not match its size");
        char text[48];
        std::snprintf(text, sizeof text, "%s iou %.3f", names[a], v.iou());
        Image im = blank(std::max(v.width * scale, textWidth(text, 2) + 12), kBand + v.height * scale);
        const int ox = (im.width - v.width * scale) / 2;
        drawText(im, (im.width - textWidth(text, 2)) / 2, 8, text, 2, {{40, 40, 40}});
        for (int y = 0; y < v.height; ++y)
            for (int x = 0; x < v.width; ++x) {
                const uint8_t p = v.pixel[size_t(y) * size_t(v.width) + size_t(x)];
                if (!p) continue;
                const std::array<uint8_t, 3>& c = p == (SilhouetteView::kModel | SilhouetteView::kTarget) ? kSilhouetteBoth
                                                  : p & SilhouetteView::kModel                             ? kSilhouetteModel
                                                                                                            : kSilhouetteTarget;
                for (int sy = 0; sy < scale; ++sy)
                    for (int sx = 0; sx < scale; ++sx) {
                        const size_t q = 3 * (size_t(kBand + y * scale + sy) * size_t(im.width) + size_t(ox + x * scale + sx));
                        for (int k = 0; k < 3; ++k) im.rgb[q + size_t(k)] = c[size_t(k)];
                    }
            }
        panels.push_back(std::move(im));
    }
    Image views3 = tile(panels, 3, 6);
    // The legend under the views, each word in its colour.
    Image legend = blank(views3.width, kSilhouetteLegendHeight);
    const std::pair<const char*, std::array<uint8_t, 3>> words[3] = {
        {"both", kSilhouetteBoth}, {"model only", kSilhouetteModel}, {"target only", kSilhouetteTarget}};
    int width = 0;
    for (const auto& w : words) width += textWidth(w.first, 2) + 24;
    int x = std::max(0, (legend.width - width) / 2);
    for (const auto& w : words) {
        drawText(legend, x, 6, w.first, 2, w.second);
        x += textWidth(w.first, 2) + 24;
    }
    Image out = blank(views3.width, views3.height + legend.height);
    std::copy(views3.rgb.begin(), views3.rgb.end(), out.rgb.begin());
    std::copy(legend.rgb.begin(), legend.rgb.end(), out.rgb.begin() + std::ptrdiff_t(views3.rgb.size()));
    return out;
}

Image framesPicture(const PictureParts& parts, const std::vector<double>& times,
                    const std::vector<std::vector<RigidTransform>>& poses, const std::vector<Vec3>& pivots,
                    const PicturesOptions& o) {
    if (times.empty() || o.frames < 1) throw std::invalid_argument("framesPicture: no keyframes");
    std::vector<double> moments;
    const double t0 = times.front(), t1 = times.back();
    for (int k = 0; k < o.frames; ++k) moments.push_back(o.frames == 1 ? t1 : t0 + (t1 - t0) * k / (o.frames - 1));
    std::vector<std::vector<RigidTransform>> at;
    for (double t : moments) at.push_back(sampleAnimation(times, poses, pivots, t));
    const Box3 frame = animationBounds(parts, at);
    std::vector<Image> panels;
    PicturesOptions small = o;
    for (size_t k = 0; k < moments.size(); ++k) {
        panels.push_back(panel(posedItems(parts, at[k]), frame, small));
        char text[32];
        std::snprintf(text, sizeof text, "time %.2f s", moments[k]);
        label(panels.back(), text);
    }
    return tile(panels, o.columns, 6);
}

}  // namespace transformable
