#include "transformable/io/ViewerIO.h"

#include "transformable/Error.h"

#include <cstddef>
#include <fstream>

#if TRANSFORMABLE_HAVE_VIEWER
extern const unsigned char transformable_viewer_template[];
extern const std::size_t transformable_viewer_template_size;
#endif

namespace transformable::io {

#if TRANSFORMABLE_HAVE_VIEWER
namespace {

std::string escapeHtml(const std::string& s) {
    std::string r;
    for (char c : s) {
        switch (c) {
            case '&': r += "&amp;"; break;
            case '<': r += "&lt;"; break;
            case '>': r += "&gt;"; break;
            case '"': r += "&quot;"; break;
            case '\'': r += "&#39;"; break;
            default: r += c;
        }
    }
    return r;
}

}  // namespace
#endif

std::string base64(const std::string& bytes) {
    static const char* const abc = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string r;
    r.reserve((bytes.size() + 2) / 3 * 4);
    size_t i = 0;
    for (; i + 2 < bytes.size(); i += 3) {
        const unsigned v = unsigned((unsigned char)bytes[i]) << 16 | unsigned((unsigned char)bytes[i + 1]) << 8 |
                           unsigned((unsigned char)bytes[i + 2]);
        r += abc[v >> 18 & 63], r += abc[v >> 12 & 63], r += abc[v >> 6 & 63], r += abc[v & 63];
    }
    if (i < bytes.size()) {
        unsigned v = unsigned((unsigned char)bytes[i]) << 16;
        if (i + 1 < bytes.size()) v |= unsigned((unsigned char)bytes[i + 1]) << 8;
        r += abc[v >> 18 & 63], r += abc[v >> 12 & 63];
        r += i + 1 < bytes.size() ? abc[v >> 6 & 63] : '=';
        r += '=';
    }
    return r;
}

bool viewerAvailable() {
#if TRANSFORMABLE_HAVE_VIEWER
    return true;
#else
    return false;
#endif
}

void writeViewerHtml(const std::string& path, const std::string& glbBytes, const std::string& title,
                     const std::string& targetGlbBytes) {
#if TRANSFORMABLE_HAVE_VIEWER
    const std::string page(reinterpret_cast<const char*>(transformable_viewer_template), transformable_viewer_template_size);
    const std::string titleKey = "@@TRANSFORMABLE_TITLE@@", glbKey = "@@TRANSFORMABLE_GLB_BASE64@@",
                      targetKey = "@@TRANSFORMABLE_TARGET_BASE64@@";
    const size_t t = page.find(titleKey), g = page.find(glbKey), tg = page.find(targetKey);
    if (t == std::string::npos || g == std::string::npos || tg == std::string::npos || t > g || g > tg)
        throw RuntimeFailure(path, "the embedded viewer template lacks its title, .glb and target markers");
    // Assembled from the pieces, so nothing substituted is searched again.
    std::ofstream out(path, std::ios::binary);
    if (!out) throw RuntimeFailure(path, "cannot write");
    out << page.substr(0, t) << escapeHtml(title) << page.substr(t + titleKey.size(), g - t - titleKey.size())
        << base64(glbBytes) << page.substr(g + glbKey.size(), tg - g - glbKey.size()) << base64(targetGlbBytes)
        << page.substr(tg + targetKey.size());
    if (!out) throw RuntimeFailure(path, "cannot write");
#else
    (void)glbBytes;
    (void)title;
    (void)targetGlbBytes;
    throw RuntimeFailure(path, "this build has no web viewer (node and npm were missing at build time)");
#endif
}

}  // namespace transformable::io
