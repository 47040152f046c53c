#include "transformable/io/ImageIO.h"

#include "transformable/Error.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <nlohmann/json.hpp>
#include <png.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

namespace transformable::io {

namespace {

const char* const kCryptoLayer = "CryptoObject";
const char* const kRgba = "RGBA";

std::string hex8(uint32_t v) {
    char s[9];
    std::snprintf(s, sizeof s, "%08x", v);
    return s;
}

struct PngWrite {
    png_structp png = nullptr;
    png_infop info = nullptr;
    ~PngWrite() { png_destroy_write_struct(&png, &info); }
};
struct PngRead {
    png_structp png = nullptr;
    png_infop info = nullptr;
    ~PngRead() { png_destroy_read_struct(&png, &info, nullptr); }
};
struct FileCloser {
    void operator()(std::FILE* f) const {
        if (f) std::fclose(f);
    }
};

// libpng reports an error by longjmp to the last setjmp. Every call into it happens in one
// of these three functions, which own no C++ object, so a jump skips no destructor; the
// callers allocate before and throw after.
bool pngWrite(png_structp png, png_infop info, std::FILE* f, const unsigned char* rgb, int width, int height,
              png_text* chunks, int chunkCount) {
    if (setjmp(png_jmpbuf(png))) return false;
    png_init_io(png, f);
    png_set_IHDR(png, info, png_uint_32(width), png_uint_32(height), 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_set_sRGB_gAMA_and_cHRM(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
    if (chunkCount > 0) png_set_text(png, info, chunks, chunkCount);
    png_write_info(png, info);
    for (int y = 0; y < height; ++y) png_write_row(png, const_cast<png_bytep>(rgb + 3 * size_t(y) * size_t(width)));
    png_write_end(png, nullptr);
    return true;
}
// Reads the header and sets up 8-bit RGB rows (interlaced images de-interlaced); gives the
// size, the bytes per row and the number of passes over the rows.
bool pngReadHeader(png_structp png, png_infop info, std::FILE* f, png_uint_32* width, png_uint_32* height,
                   size_t* rowBytes, int* passes) {
    if (setjmp(png_jmpbuf(png))) return false;
    png_init_io(png, f);
    png_read_info(png, info);
    png_set_strip_16(png);
    png_set_strip_alpha(png);
    png_set_palette_to_rgb(png);
    png_set_gray_to_rgb(png);
    *passes = png_set_interlace_handling(png);
    png_read_update_info(png, info);
    *width = png_get_image_width(png, info);
    *height = png_get_image_height(png, info);
    *rowBytes = png_get_rowbytes(png, info);
    return true;
}
bool pngReadRows(png_structp png, unsigned char* rgb, size_t rowBytes, png_uint_32 height, int passes) {
    if (setjmp(png_jmpbuf(png))) return false;
    for (int pass = 0; pass < passes; ++pass)
        for (png_uint_32 y = 0; y < height; ++y) png_read_row(png, rgb + rowBytes * y, nullptr);
    return true;
}

}  // namespace

uint32_t murmurHash3(const std::string& bytes, uint32_t seed) {
    const auto* data = reinterpret_cast<const uint8_t*>(bytes.data());
    const size_t len = bytes.size();
    const uint32_t c1 = 0xcc9e2d51u, c2 = 0x1b873593u;
    auto rotl = [](uint32_t x, int r) { return (x << r) | (x >> (32 - r)); };
    uint32_t h = seed;
    const size_t blocks = len / 4;
    for (size_t i = 0; i < blocks; ++i) {
        uint32_t k = uint32_t(data[4 * i]) | uint32_t(data[4 * i + 1]) << 8 | uint32_t(data[4 * i + 2]) << 16 |
                     uint32_t(data[4 * i + 3]) << 24;
        k *= c1;
        k = rotl(k, 15);
        k *= c2;
        h ^= k;
        h = rotl(h, 13);
        h = h * 5 + 0xe6546b64u;
    }
    const uint8_t* tail = data + 4 * blocks;
    uint32_t k = 0;
    switch (len & 3) {
    case 3: k ^= uint32_t(tail[2]) << 16; [[fallthrough]];
    case 2: k ^= uint32_t(tail[1]) << 8; [[fallthrough]];
    case 1:
        k ^= uint32_t(tail[0]);
        k *= c1;
        k = rotl(k, 15);
        k *= c2;
        h ^= k;
    }
    h ^= uint32_t(len);
    h ^= h >> 16;
    h *= 0x85ebca6bu;
    h ^= h >> 13;
    h *= 0xc2b2ae35u;
    h ^= h >> 16;
    return h;
}

float cryptomatteId(const std::string& name) {
    const uint32_t h = murmurHash3(name);
    uint32_t exponent = (h >> 23) & 0xffu;
    exponent = std::min(std::max(exponent, 1u), 254u);
    const uint32_t bits = (h & 0x80000000u) | (exponent << 23) | (h & 0x7fffffu);
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
}

std::string cryptomatteHex(const std::string& name) {
    const float f = cryptomatteId(name);
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    return hex8(bits);
}

void writePng(const std::string& path, const Image& image, const std::map<std::string, std::string>& text) {
    if (image.width <= 0 || image.height <= 0 || image.rgb.size() != size_t(image.width) * size_t(image.height) * 3)
        throw std::invalid_argument("writePng: malformed image");
    std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "wb"));
    if (!f) throw RuntimeFailure(path, "cannot write");
    PngWrite w;
    w.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    if (!w.png) throw RuntimeFailure(path, "libpng: cannot create a writer");
    w.info = png_create_info_struct(w.png);
    if (!w.info) throw RuntimeFailure(path, "libpng: cannot create a writer");
    std::vector<png_text> chunks;
    std::vector<std::string> keys, values;
    keys.reserve(text.size());
    values.reserve(text.size());
    for (const auto& kv : text) {
        keys.push_back(kv.first.substr(0, 79));
        values.push_back(kv.second);
        png_text t{};
        t.compression = PNG_TEXT_COMPRESSION_NONE;
        t.key = keys.back().data();
        t.text = values.back().data();
        t.text_length = values.back().size();
        chunks.push_back(t);
    }
    if (!pngWrite(w.png, w.info, f.get(), image.rgb.data(), image.width, image.height, chunks.data(), int(chunks.size())))
        throw RuntimeFailure(path, "libpng: write failed");
    if (std::fclose(f.release()) != 0) throw RuntimeFailure(path, "cannot write (the file did not close)");
}

Image readPng(const std::string& path) {
    std::unique_ptr<std::FILE, FileCloser> f(std::fopen(path.c_str(), "rb"));
    if (!f) throw InputError(path, "cannot open");
    PngRead r;
    r.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    if (!r.png) throw RuntimeFailure(path, "libpng: cannot create a reader");
    r.info = png_create_info_struct(r.png);
    if (!r.info) throw RuntimeFailure(path, "libpng: cannot create a reader");
    png_uint_32 width = 0, height = 0;
    size_t rowBytes = 0;
    int passes = 1;
    if (!pngReadHeader(r.png, r.info, f.get(), &width, &height, &rowBytes, &passes))
        throw InputError(path, "not a readable PNG");
    if (width == 0 || height == 0 || rowBytes != 3 * size_t(width))
        throw InputError(path, "not a readable PNG (unexpected row layout)");
    if (size_t(width) * size_t(height) > (size_t(1) << 28))
        throw InputError(path, "a PNG of " + std::to_string(width) + " x " + std::to_string(height) + " pixels is too large");
    Image im;
    im.width = int(width);
    im.height = int(height);
    im.rgb.resize(rowBytes * height);
    if (!pngReadRows(r.png, im.rgb.data(), rowBytes, height, passes)) throw InputError(path, "not a readable PNG");
    return im;
}

void writeMasksExr(const std::string& path, const RenderResult& m, const std::vector<std::string>& names,
                   const Camera& camera, const std::map<std::string, std::string>& metadata) {
    const int W = m.width, H = m.height;
    const size_t N = size_t(W) * size_t(H);
    if (W <= 0 || H <= 0 || m.id.size() != N) throw std::invalid_argument("writeMasksExr: malformed render");
    Imf::Header header(W, H);
    header.compression() = Imf::ZIP_COMPRESSION;
    // The camera, as OpenEXR's standard attributes (row-vector matrices: the transpose).
    auto m44 = [](const std::array<double, 16>& c) {
        Imath::M44f r;
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) r[i][j] = float(c[size_t(i * 4 + j)]);
        return r;
    };
    Imf::addWorldToCamera(header, m44(camera.worldToCamera()));
    Imf::addWorldToNDC(header, m44(camera.worldToNDC()));
    for (const auto& kv : metadata) header.insert(kv.first, Imf::StringAttribute(kv.second));
    header.insert("transformable/partId", Imf::StringAttribute("0 = background, i + 1 = part i of the manifest order"));
    header.insert("transformable/fov_y_deg", Imf::StringAttribute(std::to_string(camera.fovYDeg)));
    // Cryptomatte metadata: the key is the first 7 hex digits of the layer name's hash.
    const std::string key = hex8(murmurHash3(kCryptoLayer)).substr(0, 7);
    nlohmann::json manifest = nlohmann::json::object();
    for (const std::string& n : names) manifest[n] = cryptomatteHex(n);
    const std::string prefix = "cryptomatte/" + key + "/";
    header.insert(prefix + "name", Imf::StringAttribute(kCryptoLayer));
    header.insert(prefix + "hash", Imf::StringAttribute("MurmurHash3_32"));
    header.insert(prefix + "conversion", Imf::StringAttribute("uint32_to_float32"));
    header.insert(prefix + "manifest", Imf::StringAttribute(manifest.dump()));

    std::vector<float> idFloat(names.size() + 1, 0.0f);  // by part id; 0 stays 0 (no object)
    for (size_t i = 0; i < names.size(); ++i) idFloat[i + 1] = cryptomatteId(names[i]);
    const int layers = 3;
    std::vector<std::vector<float>> crypto(size_t(4 * layers), std::vector<float>(N, 0.0f));
    for (size_t p = 0; p < N; ++p)
        for (int r = 0; r < std::min(m.ranks, 2 * layers); ++r) {
            const uint32_t id = m.rankId[size_t(m.ranks) * p + size_t(r)];
            if (id == 0) continue;
            if (id >= idFloat.size()) throw std::invalid_argument("writeMasksExr: id without a name");
            crypto[size_t(2 * r)][p] = idFloat[id];
            crypto[size_t(2 * r + 1)][p] = m.rankCoverage[size_t(m.ranks) * p + size_t(r)];
        }

    Imf::FrameBuffer fb;
    auto addFloat = [&](const std::string& name, const float* base, size_t stride) {
        header.channels().insert(name, Imf::Channel(Imf::FLOAT));
        fb.insert(name, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(base)), sizeof(float) * stride,
                                   sizeof(float) * stride * size_t(W)));
    };
    for (int k = 0; k < 4; ++k) addFloat(std::string(1, kRgba[k]), m.rgba.data() + k, 4);
    header.channels().insert("partId", Imf::Channel(Imf::UINT));
    fb.insert("partId", Imf::Slice(Imf::UINT, reinterpret_cast<char*>(const_cast<uint32_t*>(m.id.data())),
                                   sizeof(uint32_t), sizeof(uint32_t) * size_t(W)));
    addFloat("Z", m.depth.data(), 1);
    const char* axes[3] = {"N.x", "N.y", "N.z"};
    for (int k = 0; k < 3; ++k) addFloat(axes[k], m.normal.data() + k, 3);
    for (int l = 0; l < layers; ++l)
        for (int k = 0; k < 4; ++k) {
            char name[32];
            std::snprintf(name, sizeof name, "%s%02d.%c", kCryptoLayer, l, kRgba[k]);
            addFloat(name, crypto[size_t(4 * l + k)].data(), 1);
        }
    try {
        Imf::OutputFile file(path.c_str(), header);
        file.setFrameBuffer(fb);
        file.writePixels(H);
    } catch (const std::exception& e) {
        throw RuntimeFailure(path, std::string("cannot write the EXR: ") + e.what());
    }
}

MasksExr readMasksExr(const std::string& path) {
    if (!std::filesystem::is_regular_file(path)) throw InputError(path, "no such file");
    try {
        Imf::InputFile file(path.c_str());
        const Imath::Box2i dw = file.header().dataWindow();
        MasksExr r;
        r.width = dw.max.x - dw.min.x + 1;
        r.height = dw.max.y - dw.min.y + 1;
        const size_t N = size_t(r.width) * size_t(r.height);
        for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it)
            r.channels.push_back(it.name());
        for (auto it = file.header().begin(); it != file.header().end(); ++it)
            if (const auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute())) r.strings[it.name()] = s->value();
        if (const auto* w2c = file.header().findTypedAttribute<Imf::M44fAttribute>("worldToCamera")) {
            // Rows 0..2 of the rotation are the camera's right, up and forward axes (transposed storage).
            const Imath::M44f& m = w2c->value();
            const Vec3 right(m[0][0], m[1][0], m[2][0]), up(m[0][1], m[1][1], m[2][1]), fwd(m[0][2], m[1][2], m[2][2]);
            const Vec3 t(m[3][0], m[3][1], m[3][2]);
            r.camera.eye = -(t.x * right + t.y * up + t.z * fwd);
            r.camera.target = r.camera.eye + fwd;
            r.camera.up = up;
        }
        if (r.strings.count("transformable/fov_y_deg")) r.camera.fovYDeg = std::stod(r.strings["transformable/fov_y_deg"]);
        r.camera.width = r.width;
        r.camera.height = r.height;
        r.partId.assign(N, 0);
        r.depth.assign(N, 0.0f);
        r.crypto.assign(12, std::vector<float>(N, 0.0f));
        Imf::FrameBuffer fb;
        const size_t row = size_t(r.width);
        auto base = [&](auto* data) {  // the data window may not start at 0
            return reinterpret_cast<char*>(data - (size_t(dw.min.y) * row + size_t(dw.min.x)));
        };
        fb.insert("partId", Imf::Slice(Imf::UINT, base(r.partId.data()), sizeof(uint32_t), sizeof(uint32_t) * row));
        fb.insert("Z", Imf::Slice(Imf::FLOAT, base(r.depth.data()), sizeof(float), sizeof(float) * row));
        for (int l = 0; l < 3; ++l)
            for (int k = 0; k < 4; ++k) {
                char name[32];
                std::snprintf(name, sizeof name, "%s%02d.%c", kCryptoLayer, l, kRgba[k]);
                fb.insert(name, Imf::Slice(Imf::FLOAT, base(r.crypto[size_t(4 * l + k)].data()), sizeof(float),
                                           sizeof(float) * row));
            }
        file.setFrameBuffer(fb);
        file.readPixels(dw.min.y, dw.max.y);
        return r;
    } catch (const Error&) {
        throw;
    } catch (const std::exception& e) {
        throw InputError(path, std::string("not a readable EXR: ") + e.what());
    }
}

}  // namespace transformable::io
