// io/ViewerIO.h: viewer.html, one self-contained page that plays a .glb.
//
// In: the bytes of a .glb and a title. Out: an HTML file with the three.js viewer (built from
// web/ by npm at build time and embedded in the program) and the .glb inlined as base64: play
// and pause, a time scrubber, the part name on hover; it opens from file:// with no network.
// Throws RuntimeFailure when the program was built without node and npm (no viewer template).
#pragma once

#include <string>

namespace transformable::io {

bool viewerAvailable();  // false when built without the viewer template
// `targetGlbBytes`: the prepared target model (target.glb), shown as a ghost with a toggle;
// empty for none.
void writeViewerHtml(const std::string& path, const std::string& glbBytes, const std::string& title,
                     const std::string& targetGlbBytes = "");
std::string base64(const std::string& bytes);  // standard alphabet with '=' padding

}  // namespace transformable::io
