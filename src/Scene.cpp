// The weight profiles of Scene.h (docs/design.md 6b).
#include "transformable/Scene.h"

namespace transformable {

ObjectiveWeights weightsFor(WeightProfile profile) {
    ObjectiveWeights w;  // the paper's numbers
    if (profile == WeightProfile::Design) {
        // docs/design.md 6b: Q2 and Q3 scaled by the measured ratio of their bounding-box to
        // their exact values (geometric mean over the paper scenes at resolution 128, seed 1:
        // Q2 x22, Q3 x0.65), so they weigh what they weighed in the paper's runs; and Q6.
        w.w2 = 22.0;
        w.w3 = 1.1;
        w.w6 = 1.0;
    }
    return w;
}

Vec3 upAxis(const Scene& scene) { return scene.up == "z" ? Vec3(0, 0, 1) : Vec3(0, 1, 0); }

ObjectiveWeights effectiveWeights(const Scene& scene) {
    ObjectiveWeights w = weightsFor(scene.weightProfile);
    const ObjectiveWeights& o = scene.weights;
    for (const std::string& k : scene.weightOverrides) {
        if (k == "w1") w.w1 = o.w1;
        else if (k == "w1p") w.w1p = o.w1p;
        else if (k == "w2") w.w2 = o.w2;
        else if (k == "w3") w.w3 = o.w3;
        else if (k == "w4") w.w4 = o.w4;
        else if (k == "w4p") w.w4p = o.w4p;
        else if (k == "w5") w.w5 = o.w5;
        else if (k == "w6") w.w6 = o.w6;
        else if (k == "w7") w.w7 = o.w7;
    }
    return w;
}

}  // namespace transformable
