// The Embree renderer, the EXR part masks with Cryptomatte, and the pictures.
#include "Rasterize.h"
#include "Shapes.h"

#include "transformable/Error.h"
#include "transformable/Pictures.h"
#include "transformable/Render.h"
#include "transformable/io/ImageIO.h"

#include <gtest/gtest.h>
#include <png.h>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>

namespace tf = transformable;
using tf::Vec3;

namespace {

std::string tmpPath(const std::string& name) {
    return (std::filesystem::temp_directory_path() / ("transformable_test_render_" + name)).string();
}

std::map<uint32_t, size_t> counts(const std::vector<uint32_t>& ids) {
    std::map<uint32_t, size_t> c;
    for (uint32_t i : ids) ++c[i];
    return c;
}

struct ThreeParts {
    std::vector<tf::TriangleMesh> meshes{shapes::box(Vec3(-1, -1, -1), Vec3(1, 1, 1)),
                                         shapes::sphere(Vec3(0), 0.8, 96, 48),
                                         shapes::cylinder(0.4, -1.5, 1.5, 64)};
    std::vector<tf::RenderItem> items(double angle = 0.0) const {
        std::vector<tf::RenderItem> v(3);
        for (size_t i = 0; i < 3; ++i) {
            v[i].mesh = &meshes[i];
            v[i].id = uint32_t(i + 1);
            v[i].colour = {{0.2f * float(i + 1), 0.5f, 0.9f - 0.2f * float(i)}};
        }
        v[1].pose.translation = Vec3(1.9, 0.3, 0.2);
        v[2].pose = tf::RigidTransform::fromQuaternion(std::cos(angle / 2), std::sin(angle / 2), 0, 0, Vec3(-1.6, 0.0, 0.6));
        return v;
    }
};

}  // namespace

TEST(Cryptomatte, HashesMatchTheSpecificationExamples) {
    // The manifest examples of the Cryptomatte specification 1.1.
    EXPECT_EQ(tf::io::cryptomatteHex("bunny"), "13851a76");
    EXPECT_EQ(tf::io::cryptomatteHex("default"), "42c9679f");
    // MurmurHash3_x86_32 reference values.
    EXPECT_EQ(tf::io::murmurHash3(""), 0u);
    EXPECT_EQ(tf::io::murmurHash3("", 1), 0x514E28B7u);
    EXPECT_EQ(tf::io::murmurHash3("Hello, world!", 1234), 0xFAF6CDB3u);
    for (const char* n : {"a", "torso", "upper_arm.L", "shin.R"}) EXPECT_TRUE(std::isfinite(tf::io::cryptomatteId(n))) << n;
}

TEST(Render, FrameBoxKeepsEveryCornerInTheImage) {
    tf::Box3 b;
    b.extend(Vec3(-3, 0, -1));
    b.extend(Vec3(5, 2, 1));
    for (const Vec3 dir : {Vec3(0, 0, -1), Vec3(-1, -1, -1), Vec3(0.3, -0.2, 1)}) {
        const tf::Camera c = tf::frameBox(b, 320, 200, dir);
        const Vec3 f = c.forward(), r = c.right(), u = c.upward();
        const double ty = std::tan(0.5 * c.fovYDeg * M_PI / 180.0), tx = ty * 320 / 200;
        for (int k = 0; k < 8; ++k) {
            const Vec3 p = Vec3(k & 1 ? b.max.x : b.min.x, k & 2 ? b.max.y : b.min.y, k & 4 ? b.max.z : b.min.z) - c.eye;
            const double z = glm::dot(p, f);
            ASSERT_GT(z, 0.0);
            EXPECT_LE(std::abs(glm::dot(p, r) / z), tx * 1.0001);
            EXPECT_LE(std::abs(glm::dot(p, u) / z), ty * 1.0001);
        }
    }
}

TEST(Render, PartPixelCountsMatchAnIndependentRasterizer) {
    ThreeParts s;
    for (double angle : {0.0, 0.7}) {
        const auto items = s.items(angle);
        const tf::Camera cam = tf::frameBox(tf::itemBounds(items), 400, 300, Vec3(-0.5, -0.4, -0.8));
        const tf::RenderResult r = tf::render(items, cam);
        const auto ours = counts(r.id), theirs = counts(testutil::rasterize(items, cam));
        for (uint32_t id = 1; id <= 3; ++id) {
            ASSERT_GT(theirs.count(id), 0u) << id;
            const double a = double(ours.count(id) ? ours.at(id) : 0), b = double(theirs.at(id));
            EXPECT_NEAR(a, b, 0.01 * b) << "part " << id << " at angle " << angle;
        }
        for (uint32_t v : r.id) ASSERT_LE(v, 3u);
    }
}

TEST(Render, CoverageIsAPartitionOfTheSamples) {
    ThreeParts s;
    const auto items = s.items();
    const tf::Camera cam = tf::frameBox(tf::itemBounds(items), 160, 120);
    tf::RenderOptions o;
    o.samplesPerAxis = 4;
    const tf::RenderResult r = tf::render(items, cam, o);
    size_t edges = 0;
    for (size_t p = 0; p < r.id.size(); ++p) {
        float sum = 0.0f, prev = 2.0f;
        for (int k = 0; k < r.ranks; ++k) {
            const float c = r.rankCoverage[size_t(r.ranks) * p + size_t(k)];
            EXPECT_LE(c, prev);  // ranked, most first
            prev = c;
            sum += c;
        }
        EXPECT_NEAR(sum, r.rgba[4 * p + 3], 1e-6);  // coverage of all ids = alpha
        if (sum > 0.0f && sum < 1.0f) ++edges;
        if (r.id[p] != 0 && r.rankCoverage[size_t(r.ranks) * p] == 1.0f) {
            EXPECT_EQ(r.rankId[size_t(r.ranks) * p], r.id[p]);
        }
    }
    EXPECT_GT(edges, 50u);  // anti-aliased silhouettes have partial coverage
}

TEST(Render, SameImageOnOneAndTwoThreads) {
    ThreeParts s;
    const auto items = s.items(0.3);
    const tf::Camera cam = tf::frameBox(tf::itemBounds(items), 200, 150);
    tf::RenderResult a, b;
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        a = tf::render(items, cam);
    }
    {
        tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
        b = tf::render(items, cam);
    }
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.depth, b.depth);
    EXPECT_EQ(a.rgba, b.rgba);
    EXPECT_EQ(a.rankId, b.rankId);
}

TEST(Render, DepthIsTheDistanceAlongTheViewAxis) {
    // A box face at z = 1 seen head-on from z = 6: depth 5 at the centre.
    const tf::TriangleMesh box = shapes::box(Vec3(-1, -1, -1), Vec3(1, 1, 1));
    tf::RenderItem it;
    it.mesh = &box;
    tf::Camera cam;
    cam.eye = Vec3(0, 0, 6);
    cam.width = 101;
    cam.height = 101;
    const tf::RenderResult r = tf::render({it}, cam);
    const size_t centre = 50 * 101 + 50;
    EXPECT_EQ(r.id[centre], 1u);
    EXPECT_NEAR(r.depth[centre], 5.0f, 1e-4);
    EXPECT_NEAR(r.normal[3 * centre + 2], 1.0f, 1e-5);
    EXPECT_EQ(r.id[0], 0u);
    EXPECT_EQ(r.depth[0], tf::kBackgroundDepth);
}

TEST(MasksExr, RoundTripWithCryptomatteManifest) {
    ThreeParts s;
    const auto items = s.items(0.5);
    const tf::Camera cam = tf::frameBox(tf::itemBounds(items), 240, 180);
    const tf::RenderResult r = tf::render(items, cam);
    const std::vector<std::string> names = {"torso", "head", "upper_arm.L"};
    const std::string path = tmpPath("masks.exr");
    tf::io::writeMasksExr(path, r, names, cam, {{"transformable/seed", "7"}});
    const tf::io::MasksExr m = tf::io::readMasksExr(path);
    ASSERT_EQ(m.width, 240);
    ASSERT_EQ(m.height, 180);
    EXPECT_EQ(m.partId, r.id);
    EXPECT_EQ(m.depth, r.depth);
    const std::set<std::string> channels(m.channels.begin(), m.channels.end());
    for (const char* c : {"R", "G", "B", "A", "partId", "Z", "N.x", "N.y", "N.z", "CryptoObject00.R", "CryptoObject00.G",
                          "CryptoObject00.B", "CryptoObject00.A", "CryptoObject01.R", "CryptoObject02.A"})
        EXPECT_TRUE(channels.count(c)) << c;
    // The metadata key: the first 7 hex digits of the hash of the layer name.
    char key[9];
    std::snprintf(key, sizeof key, "%08x", tf::io::murmurHash3("CryptoObject"));
    const std::string prefix = "cryptomatte/" + std::string(key).substr(0, 7) + "/";
    EXPECT_EQ(m.strings.at(prefix + "name"), "CryptoObject");
    EXPECT_EQ(m.strings.at(prefix + "hash"), "MurmurHash3_32");
    EXPECT_EQ(m.strings.at(prefix + "conversion"), "uint32_to_float32");
    EXPECT_EQ(m.strings.at("transformable/seed"), "7");
    const auto manifest = nlohmann::json::parse(m.strings.at(prefix + "manifest"));
    std::set<std::string> manifestNames;
    for (auto it = manifest.begin(); it != manifest.end(); ++it) {
        manifestNames.insert(it.key());
        EXPECT_EQ(it.value().get<std::string>(), tf::io::cryptomatteHex(it.key()));
    }
    EXPECT_EQ(manifestNames, std::set<std::string>(names.begin(), names.end()));
    // Where one part covers the whole pixel, rank 0 holds its ID with coverage 1.
    size_t full = 0;
    for (size_t p = 0; p < m.partId.size(); ++p) {
        ASSERT_LE(m.partId[p], 3u);
        if (m.partId[p] && m.crypto[1][p] == 1.0f) {
            EXPECT_EQ(m.crypto[0][p], tf::io::cryptomatteId(names[m.partId[p] - 1]));
            ++full;
        }
        if (!m.partId[p] && m.crypto[1][p] == 0.0f) {
            EXPECT_EQ(m.crypto[0][p], 0.0f);
        }
    }
    EXPECT_GT(full, 1000u);
    std::filesystem::remove(path);
}

TEST(MasksExr, UnreadableFileIsInputError) {
    const std::string path = tmpPath("bad.exr");
    {
        std::ofstream f(path);
        f << "not an exr";
    }
    EXPECT_THROW(tf::io::readMasksExr(path), tf::InputError);
    EXPECT_THROW(tf::io::readMasksExr(tmpPath("missing.exr")), tf::InputError);
    std::filesystem::remove(path);
}

TEST(Pictures, TextDrawsInkInsideItsBox) {
    tf::Image im;
    im.width = 100;
    im.height = 30;
    im.rgb.assign(100 * 30 * 3, 255);
    tf::drawText(im, 2, 2, "time 1.5 s", 2, {{0, 0, 0}});
    size_t ink = 0;
    int maxX = 0, maxY = 0;
    for (int y = 0; y < 30; ++y)
        for (int x = 0; x < 100; ++x)
            if (im.rgb[3 * size_t(y * 100 + x)] == 0) ++ink, maxX = std::max(maxX, x), maxY = std::max(maxY, y);
    EXPECT_GT(ink, 60u);
    EXPECT_LT(maxX, 2 + tf::textWidth("time 1.5 s", 2));
    EXPECT_LT(maxY, 2 + 14);
}

TEST(Pictures, PreviewHasAPanelPerModelAndRoundTripsThroughPng) {
    ThreeParts s;
    tf::PictureParts parts;
    parts.meshes = s.meshes;
    for (const auto& it : s.items()) parts.colours.push_back(it.colour);
    std::vector<tf::RigidTransform> moved(3);
    moved[1].translation = Vec3(0, 3, 0);
    tf::PicturesOptions o;
    o.panelWidth = 120;
    o.panelHeight = 100;
    o.samplesPerAxis = 2;
    const tf::Image two = tf::previewPicture(parts, moved, nullptr, o);
    const tf::Image three = tf::previewPicture(parts, moved, &s.meshes[0], o);
    EXPECT_EQ(two.width, 2 * 120 + 3 * 6);
    EXPECT_EQ(three.width, 3 * 120 + 4 * 6);
    EXPECT_EQ(three.height, 100 + 2 * 6);
    const std::string path = tmpPath("preview.png");
    tf::io::writePng(path, three, {{"Software", "transformable test"}});
    const tf::Image back = tf::io::readPng(path);
    EXPECT_EQ(back.width, three.width);
    EXPECT_EQ(back.height, three.height);
    EXPECT_EQ(back.rgb, three.rgb);
    // Cut short inside the pixel data, then inside the header: libpng's error jumps end as
    // InputError, with nothing leaked (the sanitizer build runs this).
    {
        std::ifstream in(path, std::ios::binary);
        const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        for (size_t keep : {bytes.size() / 2, size_t(20)}) {
            const std::string cut = tmpPath("cut.png");
            std::ofstream(cut, std::ios::binary) << bytes.substr(0, keep);
            EXPECT_THROW(tf::io::readPng(cut), tf::InputError) << keep;
            std::filesystem::remove(cut);
        }
    }
    std::filesystem::remove(path);
    // A contact sheet of 8 moments on 4 columns.
    const std::vector<double> times = {0.0, 1.0};
    const std::vector<std::vector<tf::RigidTransform>> poses = {std::vector<tf::RigidTransform>(3), moved};
    const tf::Image sheet = tf::framesPicture(parts, times, poses, {Vec3(0), Vec3(0), Vec3(0)}, o);
    EXPECT_EQ(sheet.width, 4 * 120 + 5 * 6);
    EXPECT_EQ(sheet.height, 2 * 100 + 3 * 6);
}

TEST(Render, NdcFollowsOpenExrAndColourIsPremultiplied) {
    ThreeParts s;
    const auto items = s.items();
    const tf::Camera cam = tf::frameBox(tf::itemBounds(items), 200, 100);
    const std::array<double, 16> m = cam.worldToNDC();
    auto ndc = [&](const Vec3& p) {  // column-major
        double o[4];
        for (int r = 0; r < 4; ++r) o[r] = m[size_t(r)] * p.x + m[size_t(4 + r)] * p.y + m[size_t(8 + r)] * p.z + m[size_t(12 + r)];
        return std::array<double, 2>{{o[0] / o[3], o[1] / o[3]}};
    };
    const auto centre = ndc(cam.target);
    EXPECT_NEAR(centre[0], 0.5, 1e-9);
    EXPECT_NEAR(centre[1], 0.5, 1e-9);
    // The top-left corner of the image is (0, 0), the bottom-right (1, 1).
    const double ty = std::tan(0.5 * cam.fovYDeg * M_PI / 180.0), tx = ty * 2.0;
    const Vec3 topLeft = cam.eye + cam.forward() - tx * cam.right() + ty * cam.upward();
    const Vec3 bottomRight = cam.eye + cam.forward() + tx * cam.right() - ty * cam.upward();
    EXPECT_NEAR(ndc(topLeft)[0], 0.0, 1e-9);
    EXPECT_NEAR(ndc(topLeft)[1], 0.0, 1e-9);
    EXPECT_NEAR(ndc(bottomRight)[0], 1.0, 1e-9);
    EXPECT_NEAR(ndc(bottomRight)[1], 1.0, 1e-9);
    // Premultiplied: where nothing is hit the colour is 0; the picture puts it over white.
    const tf::RenderResult r = tf::render(items, cam);
    const tf::Image im = tf::toImage(r);
    for (size_t p = 0; p < r.id.size(); ++p) {
        for (int k = 0; k < 3; ++k) ASSERT_LE(r.rgba[4 * p + size_t(k)], r.rgba[4 * p + 3] + 1e-6f);
        if (r.rgba[4 * p + 3] == 0.0f) {
            ASSERT_EQ(im.rgb[3 * p], 255);
        }
    }
}

// An Adam7-interlaced PNG (written here with libpng itself) reads back pixel for pixel.
TEST(Pictures, InterlacedPngReadsBack) {
    const int W = 37, H = 23;
    std::vector<unsigned char> rgb(size_t(W) * H * 3);
    for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<unsigned char>((i * 7919u) >> 3);
    const std::string path = tmpPath("interlaced.png");
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png_create_info_struct(png);
    std::vector<png_bytep> rows(H);
    for (int y = 0; y < H; ++y) rows[size_t(y)] = &rgb[size_t(y) * W * 3];
    if (setjmp(png_jmpbuf(png))) FAIL() << "libpng could not write the test image";
    png_init_io(png, f);
    png_set_IHDR(png, info, W, H, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_ADAM7, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    png_set_interlace_handling(png);
    png_write_image(png, rows.data());
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    const tf::Image back = tf::io::readPng(path);
    EXPECT_EQ(back.width, W);
    EXPECT_EQ(back.height, H);
    EXPECT_EQ(back.rgb, rgb);
    std::filesystem::remove(path);
}
