// PaperFigures.h: the paper's own Table 1 figures for its three scenes, so that a report can
// carry the figures of its own scene beside ours (and none for scenes not in the paper).
//
// In: a scene name ("car-robot", "cylinder-toy", "board-chair", as in scenes/). Out: that
// scene's row of the paper's Table 1, or nullptr. The times are the paper's machine's.
#pragma once

#include <string>

namespace transformable {

struct PaperTable1Row {
    const char* scene;
    int bones, virtualBones, sourceVertices, targetVertices, iterations;
    double secondsPerIteration;  // the paper's annealing, per iteration
    int treeNodes, treeEdges;    // level 1's graph
    double level1Seconds, level2Seconds;
};

inline constexpr PaperTable1Row kPaperTable1[] = {
    {"car-robot", 10, 3, 842, 2226, 7438, 16.09, 128, 448, 1.01e-4, 92.13},
    {"cylinder-toy", 5, 2, 42, 246, 26426, 0.59, 32, 80, 1.08e-5, 34.46},
    {"board-chair", 6, 4, 8, 38, 3710, 0.61, 32, 80, 9.92e-6, 58.95},
};

inline const PaperTable1Row* paperTable1(const std::string& scene) {
    for (const PaperTable1Row& r : kPaperTable1)
        if (scene == r.scene) return &r;
    return nullptr;
}

}  // namespace transformable
