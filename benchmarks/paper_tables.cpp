// paper_tables: the paper's experiments as one command, with this machine's numbers.
// Runs the three paper scenes and writes docs/results.md and docs/results.json:
//  - Table 1 beside the paper's figures (sizes, iterations, time per iteration, level 1 and 2);
//  - ours against --method naive (target IoU, self-collision, Q5, part volumes, animation
//    length, collision-free), in place of the paper's user study (Table 2);
//  - the Fig. 8 ablation (each term left out) over several seeds;
//  - exact against bounding-box volumes: the terms of one segmentation both ways, and the
//    segmentation each mode's optimizer ends at, scored exactly;
//  - the seed study: the optimizer against the naive method, and with Q2 against without
//    (Fig. 8c), per seed over many seeds, exact and bbox.
//
// Run: build/benchmarks/paper_tables [--resolution N] [--seeds K] [--study-seeds K] [--out DIR]
//      (default 64, 3, 10, docs)
#include "Scenes.h"

#include "transformable/Animate.h"
#include "transformable/CheckAnimation.h"
#include "transformable/ExtractParts.h"
#include "transformable/Kinematics.h"
#include "transformable/Pictures.h"
#include "transformable/PaperFigures.h"
#include "transformable/Pipeline.h"
#include "transformable/Version.h"
#include "transformable/io/ImageIO.h"


#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

using namespace transformable;
using nlohmann::json;

namespace {

using PaperRow = PaperTable1Row;
const auto& kPaper = kPaperTable1;

std::string num(double v, int digits = 3) {
    std::ostringstream s;
    s.precision(digits);
    s << v;
    return s.str();
}

struct Outcome {
    SegmentResult seg;
    Animation anim;
    CheckResult check;
    bool planned = false;
};

// scenes/<name> at `resolution`, with a progress line.
PreparedScene prepareNamed(const char* name, long long resolution) {
    std::fprintf(stderr, "paper_tables: %s\n", name);
    return bench::loadScene(name, resolution);
}

// The annealing every table starts from: the scene's Imax, seed 1.
SegmentOptions seedOne(const Scene& scene) {
    SegmentOptions so;
    so.maxIterations = scene.annealing.maxIterations;
    so.seed = 1;
    return so;
}

// The paper's one-level method, segmented by `so` (its method, seed, iterations, terms and
// volume mode), through the library's pipeline as `segment` or `run --weights paper --refine
// none --redesigns 0` makes it (Pipeline.h); without `plan`, the design's labels and quality
// alone (no part meshes).
Outcome runOnce(const PreparedScene& ps, const SegmentOptions& so, bool plan) {
    PreparedScene one = ps;
    one.scene.weightProfile = WeightProfile::Paper;
    one.scene.weightOverrides.clear();
    one.scene.weights = weightsFor(WeightProfile::Paper);
    one.scene.refine = RefinePreset::None;
    one.scene.volume = so.objective.volume;
    one.scene.planning.redesigns = 0;
    one.scene.annealing.seed = so.seed;
    one.scene.annealing.maxIterations = so.maxIterations;
    RunOptions ro;
    ro.method = so.method;
    ro.terms = so.objective.terms;
    ro.plan = plan;
    ro.parts = plan;
    RunResult r = runDesign(one, ro);
    Outcome o;
    o.seg = std::move(r.segmentation);
    if (plan) {
        o.anim = std::move(r.animation);
        o.check = o.anim.check;
        o.planned = true;
    }
    return o;
}

struct Spread {
    double mean = 0.0, sd = 0.0;
};
Spread spread(const std::vector<double>& v) {
    Spread r;
    if (v.empty()) return r;
    for (double x : v) r.mean += x / double(v.size());
    for (double x : v) r.sd += (x - r.mean) * (x - r.mean) / double(std::max<size_t>(1, v.size() - 1));
    r.sd = std::sqrt(r.sd);
    return r;
}
std::string show(const Spread& s) { return num(s.mean) + " ± " + num(s.sd, 2); }

// The seed study of one scene: the naive method once, then the optimizer over seeds 1..k
// with all terms and without Q2, exact and bbox (each scored exactly). Counts the seeds that
// beat naive on both target IoU and self-collision, and the seeds where dropping Q2 raised
// the self-collision (paired by seed).
void seedStudy(const char* name, const PreparedScene& ps, const SegmentOptions& so, int k, std::ostream& table,
               std::ostream& fig8c, json& js) {
    SegmentOptions naive = so;
    naive.method = SegmentMethod::Naive;
    const QualityMetrics base = runOnce(ps, naive, false).seg.quality;
    table << "| " << name << " | naive | | " << num(base.targetIou) << " | " << num(base.selfCollisionFraction) << " | | |\n";
    js["naive"] = {{"target_iou", base.targetIou}, {"self_collision_fraction", base.selfCollisionFraction}};
    for (VolumeMode mode : {VolumeMode::Exact, VolumeMode::BoundingBox}) {
        std::vector<double> collision[2];
        for (int without = 0; without < 2; ++without) {
            std::vector<double> iou, energy;
            int beats = 0;
            json runs = json::array();
            for (int seed = 1; seed <= k; ++seed) {
                SegmentOptions a = so;
                a.seed = uint64_t(seed);
                a.objective.volume = mode;
                if (without) a.objective.terms = AllTerms & ~TermQ2;
                const SegmentResult r = runOnce(ps, a, false).seg;
                iou.push_back(r.quality.targetIou);
                collision[without].push_back(r.quality.selfCollisionFraction);
                energy.push_back(r.terms.total());
                beats += r.quality.targetIou > base.targetIou && r.quality.selfCollisionFraction < base.selfCollisionFraction;
                runs.push_back({{"seed", seed},
                                {"target_iou", r.quality.targetIou},
                                {"self_collision_fraction", r.quality.selfCollisionFraction},
                                {"energy", r.terms.total()},
                                {"Q2", r.terms.q2}});
            }
            const std::string terms = without ? "without Q2" : "all";
            table << "| " << name << " | sa, " << toString(mode) << " | " << terms << " | " << show(spread(iou)) << " | "
                  << show(spread(collision[without])) << " | " << show(spread(energy)) << " | " << beats << " / " << k << " |\n";
            js[std::string(toString(mode)) + (without ? "_without_Q2" : "_all")] = {{"runs", runs}, {"beat_naive_on_both", beats}};
        }
        int raised = 0;
        for (int i = 0; i < k; ++i) raised += collision[1][size_t(i)] > collision[0][size_t(i)];
        fig8c << "| " << name << " | " << toString(mode) << " | " << show(spread(collision[0])) << " | "
              << show(spread(collision[1])) << " | " << raised << " / " << k << " |\n";
        js[std::string(toString(mode)) + "_dropping_Q2_raised_self_collision"] = raised;
    }
}

}  // namespace

// One bar of the exact-vs-bbox plot: a scene, a term (0..2 for Q1..Q3), its relative error
// (negative when the exact term is 0 and the error undefined).
struct ErrorBar {
    std::string scene;
    int term = 0;
    double relative = 0.0;
};

// A grouped bar chart of the relative errors, log scale from 1 % to 100 000 %, as PNG.
void writeErrorPlot(const std::string& path, const std::vector<ErrorBar>& bars) {
    using transformable::Image;
    const int W = 1100, H = 520, left = 110, right = 30, top = 60, bottom = 90;
    Image im;
    im.width = W;
    im.height = H;
    im.rgb.assign(size_t(W) * H * 3, 255);
    auto fill = [&](int x0, int y0, int x1, int y1, std::array<uint8_t, 3> c) {
        for (int y = std::max(0, y0); y < std::min(H, y1); ++y)
            for (int x = std::max(0, x0); x < std::min(W, x1); ++x)
                for (int k = 0; k < 3; ++k) im.rgb[3 * (size_t(y) * W + size_t(x)) + size_t(k)] = c[size_t(k)];
    };
    const double lo = 0.0, hi = 5.0;  // log10 of percent: 1 % .. 100 000 %
    auto yOf = [&](double pct) {
        const double l = std::clamp(std::log10(std::max(pct, 1.0)), lo, hi);
        return int(std::lround(top + (H - top - bottom) * (1.0 - (l - lo) / (hi - lo))));
    };
    const std::array<std::array<uint8_t, 3>, 3> colours{{{{66, 114, 196}}, {{220, 90, 60}}, {{90, 170, 90}}}};
    const std::array<uint8_t, 3> ink{{40, 40, 40}}, grid{{225, 225, 225}};
    for (int d = 0; d <= 5; ++d) {
        const int y = yOf(std::pow(10.0, d));
        fill(left, y, W - right, y + 1, grid);
        const std::string label = std::to_string(int(std::pow(10.0, d))) + "%";
        transformable::drawText(im, left - 10 - transformable::textWidth(label, 2), y - 7, label, 2, ink);
    }
    fill(left, top, left + 1, H - bottom, ink);
    fill(left, H - bottom, W - right, H - bottom + 1, ink);
    std::vector<std::string> scenes;
    for (const auto& b : bars)
        if (std::find(scenes.begin(), scenes.end(), b.scene) == scenes.end()) scenes.push_back(b.scene);
    const int groupW = (W - left - right) / std::max<int>(1, int(scenes.size())), barW = groupW / 5;
    for (size_t g = 0; g < scenes.size(); ++g) {
        const int gx = left + int(g) * groupW;
        for (const auto& b : bars) {
            if (b.scene != scenes[g]) continue;
            const int x = gx + barW + b.term * barW;
            if (b.relative < 0.0) {
                transformable::drawText(im, x + 2, H - bottom - 20, "-", 2, ink);
                continue;
            }
            fill(x + 2, yOf(100.0 * b.relative), x + barW - 2, H - bottom, colours[size_t(b.term)]);
        }
        const int scale = transformable::textWidth(scenes[g], 2) > groupW - 6 ? 1 : 2;
        transformable::drawText(im, gx + (groupW - transformable::textWidth(scenes[g], scale)) / 2, H - bottom + 12, scenes[g],
                                scale, ink);
    }
    const std::string title = "bounding-box volume terms: relative error against exact";
    transformable::drawText(im, (W - transformable::textWidth(title, 2)) / 2, 20, title, 2, ink);
    for (int k = 0; k < 3; ++k) {
        const int x = left + 20 + k * 110;
        fill(x, H - 40, x + 20, H - 26, colours[size_t(k)]);
        transformable::drawText(im, x + 28, H - 40, "Q" + std::to_string(k + 1), 2, ink);
    }
    transformable::drawText(im, left + 360, H - 40, "- : exact term is 0", 2, ink);
    transformable::io::writePng(path, im, {{"Software", "transformable paper_tables"}});
}

// Exact against bbox for one scene: the terms of the exact optimizer's segmentation (`ours`)
// evaluated both ways, and each mode's optimizer scored exactly.
void compareModes(const std::string& name, const PreparedScene& ps, const SegmentOptions& so, const Outcome& ours, json& js,
                  std::ostringstream& modes, std::ostringstream& scored, std::vector<ErrorBar>& bars) {
    const Scene& scene = ps.scene;
    const Skeleton& T = ps.prepared.target;
    ObjectiveOptions exact, bbox;
    exact.weights = bbox.weights = scene.weights;
    bbox.volume = VolumeMode::BoundingBox;
    const Solid* target = ps.hasTarget() ? &ps.target.solid : nullptr;
    Objective oe(ps.source.solid, target, T, ps.prepared.plane, ps.prepared.ds, exact);
    Objective ob(ps.source.solid, target, T, ps.prepared.plane, ps.prepared.ds, bbox);
    const ObjectiveTerms te = oe.evaluate(ours.seg.skeleton), tb = ob.evaluate(ours.seg.skeleton);
    const double e[5] = {te.q1, te.q2, te.q3, te.q4, te.q5}, b[5] = {tb.q1, tb.q2, tb.q3, tb.q4, tb.q5};
    for (int k = 0; k < 5; ++k) {
        const bool zero = std::abs(e[k]) < 1e-12;
        const double rel = zero ? 0.0 : std::abs(b[k] - e[k]) / std::abs(e[k]);
        modes << "| " << name << " | Q" << k + 1 << " | " << num(e[k], 4) << " | " << num(b[k], 4) << " | "
              << (zero ? std::string(b[k] == 0.0 ? "0" : "n/a (exact is 0)") : num(rel)) << " |\n";
        if (k < 3) bars.push_back({name, k, zero ? -1.0 : rel});
        js["exact_vs_bbox"]["Q" + std::to_string(k + 1)] = {{"exact", e[k]}, {"bbox", b[k]},
                                                             {"relative_error", zero ? json(nullptr) : json(rel)}};
    }
    SegmentOptions sb = so;
    sb.objective.volume = VolumeMode::BoundingBox;
    const Outcome byBox = runOnce(ps, sb, false);
    for (const Outcome* o : {&ours, &byBox}) {
        const ObjectiveTerms t = oe.evaluate(o->seg.skeleton);
        scored << "| " << name << " | " << (o == &ours ? "exact" : "bbox") << " | " << num(t.total(), 4) << " | "
               << num(o->seg.quality.targetIou) << " | " << num(o->seg.quality.selfCollisionFraction) << " |\n";
        js[o == &ours ? "optimizer_exact" : "optimizer_bbox"] = {{"exact_total", t.total()},
                                                                  {"target_iou", o->seg.quality.targetIou},
                                                                  {"self_collision_fraction", o->seg.quality.selfCollisionFraction}};
    }
}

int main(int argc, char** argv) {
    long long resolution = 64;
    int seeds = 3, studySeeds = 10;
    std::string outDir = std::string(TRANSFORMABLE_SOURCE_DIR) + "/docs";
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string k = argv[i];
        if (k == "--resolution") resolution = std::stoll(argv[i + 1]);
        else if (k == "--seeds") seeds = std::stoi(argv[i + 1]);
        else if (k == "--study-seeds") studySeeds = std::stoi(argv[i + 1]);
        else if (k == "--out") outDir = argv[i + 1];
    }
    json results;
    results["transformable"] = {{"version", TRANSFORMABLE_VERSION}, {"git_commit", TRANSFORMABLE_GIT_COMMIT}};
    results["resolution"] = resolution;
    results["seeds"] = seeds;
    results["study_seeds"] = studySeeds;
    std::ostringstream md;
    md << "# Results\n\nGenerated by `build/benchmarks/paper_tables --resolution " << resolution << " --seeds " << seeds
       << " --study-seeds " << studySeeds << "` (transformable " << TRANSFORMABLE_VERSION << ", " << TRANSFORMABLE_GIT_COMMIT
       << ") on this project's 2-core machine; the JSON twin is `results.json`. Every figure is from our code except the"
          " columns marked *paper*.\n\n";

    std::ostringstream t1, vs, ablation, modes, study, fig8c;
    study << "## Seed study: the optimizer against the naive method\n\nSeeds 1.." << studySeeds
          << " of the annealer (the scene's options otherwise), each segmentation scored exactly; mean ± standard deviation "
             "over the seeds. The last column counts the seeds whose result beats the naive method on both target IoU "
             "(higher) and self-collision (lower). The final energy is each run's own objective, so bbox and exact energies do "
             "not compare.\n\n| scene | method | terms | target IoU | self-collision | final energy (own volumes) "
             "| seeds beating naive on both |\n|---|---|---|---|---|---|---|\n";
    fig8c << "## Seed study: Fig. 8c, dropping Q2\n\nThe self-collision of the runs above with all terms and without Q2, "
             "and the seeds (paired) where dropping Q2 raised it.\n\n| scene | volumes | self-collision, all terms | "
             "without Q2 | seeds where it rose |\n|---|---|---|---|---|\n";
    t1 << "## Table 1\n\n| | " ;
    for (const auto& p : kPaper) t1 << p.scene << " (ours) | " << p.scene << " (paper) | ";
    t1 << "\n|---|---|---|---|---|---|---|\n";
    std::vector<std::vector<std::string>> rows(10);
    const char* labels[] = {"bones", "virtual bones", "source vertices", "target vertices", "iterations", "time per iteration (s)",
                            "tree nodes", "tree edges", "level 1 planning (s)", "level 2 planning (s)"};
    vs << "## Ours against the naive method (in place of Table 2)\n\nSeed 1, all terms.\n\n"
          "| scene | method | target IoU | self-collision | Q5 | smallest / largest part volume | animation (s) | collision-free |\n"
          "|---|---|---|---|---|---|---|---|\n";
    ablation << "## Fig. 8 ablation\n\nEach term left out in turn, seeds 1.." << seeds
             << ", means over the seeds (self-collision and target IoU scored exactly).\n\n"
                "| scene | left out | final energy | target IoU | self-collision |\n|---|---|---|---|---|\n";
    modes << "## Exact against bounding-box volumes\n\nThe three paper scenes and the real-asset scenes (truck-humanoid, "
             "jeep-humanoid, wuson-boxer: Debian's assimp-testmodels, no target model). The terms of the exact optimizer's segmentation (seed 1) "
             "evaluated both ways, with the relative error of the bounding-box figure; then each mode's optimizer, scored "
             "exactly. Q4 and Q5 are not volumes, so they are the same both ways.\n\n| scene | term | exact | bbox | relative error |\n|---|---|---|---|---|\n";
    std::vector<ErrorBar> bars;
    std::ostringstream scored;
    scored << "\n| scene | optimizer | exact Q (total) | target IoU | self-collision |\n|---|---|---|---|---|\n";

    for (const PaperRow& paper : kPaper) {
        const PreparedScene ps = prepareNamed(paper.scene, resolution);
        const Scene& scene = ps.scene;
        json js;
        const SegmentOptions so = seedOne(scene);
        const Outcome ours = runOnce(ps, so, true);
        SegmentOptions naive = so;
        naive.method = SegmentMethod::Naive;
        const Outcome base = runOnce(ps, naive, true);
        const Skeleton& T = ps.prepared.target;
        const std::vector<std::string> mine = {
            std::to_string(T.realBoneCount()), std::to_string(T.virtualBoneCount()), std::to_string(ps.inputs.source.vertices.size()),
            std::to_string(ps.inputs.targetModel.vertices.size()), std::to_string(ours.seg.iterations),
            num(ours.seg.secondsPerIteration), std::to_string(ours.anim.level1.nodes), std::to_string(ours.anim.level1.edges),
            num(ours.anim.level1Seconds), num(ours.anim.level2Seconds)};
        const std::vector<std::string> theirs = {
            std::to_string(paper.bones), std::to_string(paper.virtualBones), std::to_string(paper.sourceVertices),
            std::to_string(paper.targetVertices), std::to_string(paper.iterations), num(paper.secondsPerIteration),
            std::to_string(paper.treeNodes), std::to_string(paper.treeEdges), num(paper.level1Seconds), num(paper.level2Seconds)};
        for (size_t r = 0; r < rows.size(); ++r) {
            rows[r].push_back(mine[r]);
            rows[r].push_back(theirs[r]);
        }
        js["table1"] = {{"ours", mine}, {"paper", theirs}};
        for (const Outcome* o : {&ours, &base}) {
            double lo = 1e300, hi = 0;
            for (size_t i = 0; i < o->seg.labeling.labels(); ++i) {
                const double v = o->seg.labeling.volume(i, ps.source.solid);
                lo = std::min(lo, v);
                hi = std::max(hi, v);
            }
            const bool isOurs = o == &ours;
            vs << "| " << paper.scene << " | " << (isOurs ? "ours (sa)" : "naive") << " | " << num(o->seg.quality.targetIou) << " | "
               << num(o->seg.quality.selfCollisionFraction) << " | " << num(o->seg.terms.q5) << " | " << num(lo) << " / " << num(hi)
               << " | " << num(o->anim.times.empty() ? 0.0 : o->anim.times.back()) << " | "
               << (o->check.collisionFree ? "yes" : "no (" + std::to_string(o->check.collisions) + ")") << " |\n";
            js[isOurs ? "ours" : "naive"] = {{"target_iou", o->seg.quality.targetIou},
                                              {"self_collision_fraction", o->seg.quality.selfCollisionFraction},
                                              {"Q5", o->seg.terms.q5},
                                              {"total", o->seg.terms.total()},
                                              {"animation_seconds", o->anim.times.empty() ? 0.0 : o->anim.times.back()},
                                              {"collision_free", o->check.collisionFree}};
        }
        // Ablation.
        for (int term = -1; term < 5; ++term) {
            double energy = 0, iou = 0, collision = 0;
            for (int seed = 1; seed <= seeds; ++seed) {
                SegmentOptions a = so;
                a.seed = uint64_t(seed);
                if (term >= 0) a.objective.terms = AllTerms & ~(1u << term);
                const Outcome r = runOnce(ps, a, false);
                energy += r.seg.terms.total() / seeds;
                iou += r.seg.quality.targetIou / seeds;
                collision += r.seg.quality.selfCollisionFraction / seeds;
            }
            const std::string name = term < 0 ? "nothing" : "Q" + std::to_string(term + 1);
            ablation << "| " << paper.scene << " | " << name << " | " << num(energy) << " | " << num(iou) << " | " << num(collision) << " |\n";
            js["ablation"][name] = {{"energy", energy}, {"target_iou", iou}, {"self_collision_fraction", collision}};
        }
        compareModes(paper.scene, ps, so, ours, js, modes, scored, bars);
        seedStudy(paper.scene, ps, so, studySeeds, study, fig8c, js["seed_study"]);
        results["scenes"][paper.scene] = js;
    }
    // The real-asset scenes: exact against bbox only (no target model, so Q3 is 0 both ways).
    for (const char* name : {"truck-humanoid", "jeep-humanoid", "wuson-boxer"}) {
        const PreparedScene ps = prepareNamed(name, resolution);
        json js;
        const SegmentOptions so = seedOne(ps.scene);
        const Outcome ours = runOnce(ps, so, false);
        compareModes(name, ps, so, ours, js, modes, scored, bars);
        results["real_assets"][name] = js;
    }
    for (size_t r = 0; r < rows.size(); ++r) {
        t1 << "| " << labels[r] << " | ";
        for (const auto& c : rows[r]) t1 << c << " | ";
        t1 << "\n";
    }
    t1 << "\nOur level-1 and level-2 times are this machine's; the paper's are its own machine's. Our skeletons start both "
          "arms at one central joint, so they have fewer joint groups (tree nodes = 2^groups).\n\n";
    std::filesystem::create_directories(outDir);
    writeErrorPlot(outDir + "/exact-vs-bbox.png", bars);
    modes << "\n![Relative error of the bounding-box terms](exact-vs-bbox.png)\n\n"
             "[exact-vs-bbox.png](exact-vs-bbox.png): the relative error of each bounding-box volume term per scene, on a "
             "log scale (drawn by `paper_tables` with the project's own renderer).\n";
    md << t1.str() << vs.str() << "\n" << ablation.str() << "\n" << modes.str() << scored.str() << "\n" << study.str() << "\n"
       << fig8c.str();
    std::ofstream(outDir + "/results.md") << md.str();
    std::ofstream(outDir + "/results.json") << results.dump(2) << "\n";
    std::fprintf(stderr, "paper_tables: wrote %s/results.md and results.json\n", outDir.c_str());
    return 0;
}
