// make_scenes: generates the paper's three example scenes (Huang et al. 2015, Table 1, Figs. 1
// and 6) as OBJ models and skeleton JSON, plus a scene for the Assimp CesiumMilkTruck + BVH pair.
//
//   g++ -std=c++17 -O1 -Wall -Wextra tools/make_scenes.cpp -o /tmp/make_scenes
//   /tmp/make_scenes scenes
//
// Writes OUTDIR/board-chair/, OUTDIR/cylinder-toy/, OUTDIR/car-robot/ (each: scene.json, source
// OBJ, target OBJ, <target>.skeleton.json) and the scene.json of the real-asset scenes
// (truck-humanoid, jeep-humanoid, wuson-boxer). Every model is
// a set of closed, outward-oriented (counter-clockwise from outside) triangle shells; Y is up,
// figures face +Z, everything is mirror-symmetric about X = 0, sizes in metres. The target
// skeletons are deliberately a little lopsided (the pipeline symmetrizes them). Vertex counts
// match Table 1 (chair: 44 instead of 38). The output is deterministic (byte-identical reruns).
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

struct V {
  double x, y, z;
};
static V operator+(V a, V b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
static V operator-(V a, V b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
static V operator*(V a, double s) { return {a.x * s, a.y * s, a.z * s}; }
static V cross(V a, V b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
static double dot(V a, V b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static V unit(V a) { return a * (1.0 / std::sqrt(dot(a, a))); }
static const double kPi = 3.14159265358979323846;

[[noreturn]] static void fail(const std::string& msg) {
  std::fprintf(stderr, "make_scenes: %s\n", msg.c_str());
  std::exit(1);
}

// ---------------------------------------------------------------- mesh builder
struct Shell {
  std::string name;
  std::vector<V> v;
  std::vector<std::array<int, 3>> f;
};
using Mesh = std::vector<Shell>;

// Box with k subdivisions per edge (6k^2 + 2 vertices, 12k^2 triangles); centre c, half
// extents h along the right-handed frame (U, W, N).
static Shell tessBox(const std::string& name, V c, V h, int k, V U = {1, 0, 0}, V W = {0, 1, 0},
                     V N = {0, 0, 1}) {
  Shell s{name, {}, {}};
  std::map<std::array<int, 3>, int> index;
  auto vert = [&](std::array<int, 3> g) {
    auto it = index.find(g);
    if (it != index.end()) return it->second;
    V p = c + U * (h.x * (2 * g[0] - k) / k) + W * (h.y * (2 * g[1] - k) / k) +
          N * (h.z * (2 * g[2] - k) / k);
    s.v.push_back(p);
    return index[g] = int(s.v.size()) - 1;
  };
  for (int d = 0; d < 3; ++d) {
    int e1 = (d + 1) % 3, e2 = (d + 2) % 3;  // e1 x e2 = +d
    for (int side : {0, k})
      for (int a = 0; a < k; ++a)
        for (int b = 0; b < k; ++b) {
          auto g = [&](int i, int j) {
            std::array<int, 3> r{};
            r[d] = side, r[e1] = i, r[e2] = j;
            return vert(r);
          };
          int p00 = g(a, b), p10 = g(a + 1, b), p11 = g(a + 1, b + 1), p01 = g(a, b + 1);
          if (side == k) {
            s.f.push_back({p00, p10, p11});
            s.f.push_back({p00, p11, p01});
          } else {
            s.f.push_back({p00, p11, p10});
            s.f.push_back({p00, p01, p11});
          }
        }
  }
  return s;
}
static Shell box(const std::string& name, V c, V h) { return tessBox(name, c, h, 1); }

// Closed cylinder with n sides from p0 to p1 (2n + 2 vertices, 4n triangles).
static Shell cylinder(const std::string& name, V p0, V p1, double r, int n) {
  Shell s{name, {}, {}};
  V a = unit(p1 - p0);
  V helper = std::fabs(a.y) < 0.9 ? V{0, 1, 0} : V{1, 0, 0};
  V u = unit(cross(helper, a)), w = cross(a, u);  // u x w = a
  for (int ring = 0; ring < 2; ++ring)
    for (int i = 0; i < n; ++i) {
      double t = 2 * kPi * i / n;
      s.v.push_back((ring ? p1 : p0) + u * (r * std::cos(t)) + w * (r * std::sin(t)));
    }
  int cb = 2 * n, ct = 2 * n + 1;
  s.v.push_back(p0);
  s.v.push_back(p1);
  for (int i = 0; i < n; ++i) {
    int j = (i + 1) % n;
    s.f.push_back({i, j, n + j});
    s.f.push_back({i, n + j, n + i});
    s.f.push_back({cb, j, i});
    s.f.push_back({ct, n + i, n + j});
  }
  return s;
}

// Prism of a (y, z) polygon extruded along X from x0 to x1; caps fanned from vertex `fan`
// (the polygon must be star-shaped from it).
static Shell prismX(const std::string& name, std::vector<std::array<double, 2>> yz, double x0,
                    double x1, int fan) {
  Shell s{name, {}, {}};
  int n = int(yz.size());
  double area = 0;
  for (int i = 0; i < n; ++i) {
    auto& p = yz[i];
    auto& q = yz[(i + 1) % n];
    area += p[0] * q[1] - q[0] * p[1];
  }
  if (area < 0) {  // make it counter-clockwise in (y, z), i.e. seen from +X
    std::vector<std::array<double, 2>> rev(yz.rbegin(), yz.rend());
    yz = rev;
    fan = n - 1 - fan;
  }
  for (double x : {x0, x1})
    for (auto& p : yz) s.v.push_back({x, p[0], p[1]});
  for (int i = 0; i < n; ++i) {
    int j = (i + 1) % n;
    s.f.push_back({i, j, n + j});
    s.f.push_back({i, n + j, n + i});
  }
  for (int t = 1; t + 1 < n; ++t) {
    int b = (fan + t) % n, c = (fan + t + 1) % n;
    s.f.push_back({n + fan, n + b, n + c});
    s.f.push_back({fan, c, b});
  }
  return s;
}

static std::string mirrorName(const std::string& n) {
  auto ends = [&](const char* suf) { return n.size() >= 2 && n.compare(n.size() - 2, 2, suf) == 0; };
  if (ends(".L")) return n.substr(0, n.size() - 2) + ".R";
  if (ends(".R")) return n.substr(0, n.size() - 2) + ".L";
  return n;
}

// Adds a left-side shell and its mirror image (x -> -x, winding reversed).
static void addPair(Mesh& m, const Shell& left) {
  Shell r{mirrorName(left.name), left.v, left.f};
  for (auto& p : r.v) p.x = -p.x;
  for (auto& t : r.f) std::swap(t[1], t[2]);
  m.push_back(left);
  m.push_back(r);
}

// Makes the mirror symmetry exact to the last bit (trigonometry is not): pairs every vertex with
// the vertex nearest its mirror image, then sets both to the mirror of their average.
static void snapSymmetric(Mesh& m) {
  std::vector<V*> all;
  for (auto& s : m)
    for (auto& p : s.v) all.push_back(&p);
  for (V* p : all)
    if (std::fabs(p->x) < 1e-9) p->x = 0.0;
  for (V* p : all) {
    if (p->x <= 0) continue;
    V mp{-p->x, p->y, p->z};
    V* best = nullptr;
    double bd = 1e300;
    for (V* q : all) {
      V d = *q - mp;
      double dd = dot(d, d);
      if (dd < bd) bd = dd, best = q;
    }
    if (bd > 1e-18) fail("model is not symmetric about X = 0");
    V avg{(p->x - best->x) / 2, (p->y + best->y) / 2, (p->z + best->z) / 2};
    *p = avg;
    *best = {-avg.x, avg.y, avg.z};
  }
}

static double clean(double x) { return std::fabs(x) < 1e-12 ? 0.0 : x + 0.0; }

static void writeText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) fail("cannot write " + path.string());
  std::printf("wrote %s\n", path.string().c_str());
}

static void writeObj(const fs::path& path, Mesh m, const std::string& what) {
  snapSymmetric(m);
  size_t nv = 0, nf = 0;
  for (auto& s : m) nv += s.v.size(), nf += s.f.size();
  std::string text = "# " + what + " (generated by tools/make_scenes.cpp)\n# " +
                     std::to_string(m.size()) + " shells, " + std::to_string(nv) + " vertices, " +
                     std::to_string(nf) + " triangles\n";
  char buf[128];
  size_t base = 1;
  for (auto& s : m) {
    text += "o " + s.name + "\n";
    for (auto& p : s.v) {
      std::snprintf(buf, sizeof buf, "v %.6g %.6g %.6g\n", clean(p.x), clean(p.y), clean(p.z));
      text += buf;
    }
    for (auto& t : s.f) {
      std::snprintf(buf, sizeof buf, "f %zu %zu %zu\n", base + t[0], base + t[1], base + t[2]);
      text += buf;
    }
    base += s.v.size();
  }
  writeText(path, text);
  std::printf("  %zu shells, %zu vertices, %zu triangles\n", m.size(), nv, nf);
}

// ---------------------------------------------------------------- skeleton builder
struct Skeleton {
  std::string root;
  std::vector<ojson> joints, bones;
  int real = 0, virt = 0;

  static double r6(double x) { return clean(std::round(x * 1e6) / 1e6); }
  static ojson pos(V p) { return ojson::array({r6(p.x), r6(p.y), r6(p.z)}); }
  void central(const std::string& n, V p) {
    joints.push_back({{"name", n}, {"position", pos(p)}, {"symmetry", "central"}});
  }
  // A mirrored pair: `left` at x > 0 and the right joint where the user (sloppily) put it.
  void pair(const std::string& n, V left, V right) {
    joints.push_back({{"name", n + ".L"}, {"position", pos(left)}, {"symmetry", "left"},
                      {"mirror", n + ".R"}});
    joints.push_back({{"name", n + ".R"}, {"position", pos(right)}, {"symmetry", "right"},
                      {"mirror", n + ".L"}});
  }
  void bone(const std::string& n, const std::string& from, const std::string& to, bool isVirtual) {
    ojson b = {{"name", n}, {"from", from}, {"to", to}};
    if (isVirtual) b["virtual"] = true;
    bones.push_back(b);
    (isVirtual ? virt : real)++;
  }
  // Bones n.L and n.R; `from`/`to` name joints, with ".L"/".R" appended unless central.
  void bonePair(const std::string& n, const std::string& from, bool fromCentral,
                const std::string& to, bool isVirtual) {
    for (const char* side : {".L", ".R"})
      bone(n + side, fromCentral ? from : from + side, to + side, isVirtual);
  }
  std::string text() const {
    std::string t = "{\n  \"root\": " + ojson(root).dump() + ",\n  \"joints\": [\n";
    for (size_t i = 0; i < joints.size(); ++i)
      t += "    " + joints[i].dump() + (i + 1 < joints.size() ? ",\n" : "\n");
    t += "  ],\n  \"bones\": [\n";
    for (size_t i = 0; i < bones.size(); ++i)
      t += "    " + bones[i].dump() + (i + 1 < bones.size() ? ",\n" : "\n");
    return t + "  ]\n}\n";
  }
};

static ojson commonKeys(ojson scene) {
  scene["resolution"] = 128;
  scene["volume"] = "exact";
  scene["weights"] = "paper";  // the paper's numbers (docs/design.md 6b)
  scene["annealing"] = {{"max_iterations", 4000}, {"energy_threshold", 0.0}, {"seed", 1}};
  scene["planning"] = {{"eps_rotation_deg", 30}, {"eps_length", 0.05}, {"fps", 30}};
  return scene;
}

static void writeScene(const fs::path& outdir, const std::string& name, const std::string& src,
                       const Mesh& source, const std::string& tgt, const Mesh& target,
                       const Skeleton& sk, double regionThickness = -1.0) {
  fs::path dir = outdir / name;
  fs::create_directories(dir);
  writeObj(dir / (src + ".obj"), source, name + " source: " + src);
  writeObj(dir / (tgt + ".obj"), target, name + " target: " + tgt);
  writeText(dir / (tgt + ".skeleton.json"), sk.text());
  std::printf("  %zu joints, %d bones, %d virtual bones\n", sk.joints.size(), sk.real, sk.virt);
  ojson scene = {{"name", name},
                 {"source", src + ".obj"},
                 {"target",
                  {{"skeleton", tgt + ".skeleton.json"},
                   {"model", tgt + ".obj"},
                   {"rotate_deg", {0, 0, 0}},
                   {"scale", "fit"}}}};  // sized for the material (docs/design.md decision 1)
  scene = commonKeys(scene);
  if (regionThickness >= 0.0) scene["region_thickness"] = regionThickness;  // below 0: the default
  writeText(dir / "scene.json", scene.dump(2) + "\n");
}

// A scene that only names files installed elsewhere (the real assets): its folder and
// scene.json, named after the scene.
static void writeAssetScene(const fs::path& outdir, const ojson& scene) {
  const fs::path dir = outdir / scene["name"].get<std::string>();
  fs::create_directories(dir);
  writeText(dir / "scene.json", commonKeys(scene).dump(2) + "\n");
}

// ---------------------------------------------------------------- scenes
// Board (8 vertices) standing on the floor -> chair: L-shaped seat + backrest and four legs
// (44 vertices; the paper's has 38). Skeleton: seat, backrest, 4 legs; 4 virtual rails.
static void boardChair(const fs::path& out) {
  Mesh board{box("board", {0, 0.6, 0}, {0.25, 0.6, 0.025})};

  const double w = 0.225, t = 0.04;  // chair half width/depth, panel and leg thickness
  Mesh chair;
  chair.push_back(prismX("seat_back",
                         {{0.42, w}, {0.46, w}, {0.46, -w + t}, {0.95, -w + t}, {0.95, -w}, {0.42, -w}},
                         -w, w, 2));
  for (double z : {w - t / 2, -w + t / 2})
    addPair(chair, box(z > 0 ? "leg_front.L" : "leg_rear.L", {w - t / 2, 0.2125, z},
                       {t / 2, 0.2125, t / 2}));

  Skeleton sk;
  sk.root = "seat_rear";
  sk.central("seat_rear", {0, 0.44, -0.205});
  sk.central("seat_front", {0, 0.44, 0.205});
  sk.central("back_top", {0.01, 0.93, -0.205});  // 1 cm off the sagittal plane
  sk.pair("hip_front", {0.205, 0.44, 0.205}, {-0.19, 0.435, 0.21});
  sk.pair("hip_rear", {0.205, 0.44, -0.205}, {-0.21, 0.445, -0.2});
  sk.pair("foot_front", {0.205, 0.02, 0.205}, {-0.2, 0.015, 0.195});
  sk.pair("foot_rear", {0.205, 0.02, -0.205}, {-0.215, 0.03, -0.195});
  sk.bone("seat", "seat_rear", "seat_front", false);
  sk.bone("backrest", "seat_rear", "back_top", false);
  sk.bonePair("rail_front", "seat_front", true, "hip_front", true);
  sk.bonePair("rail_rear", "seat_rear", true, "hip_rear", true);
  sk.bonePair("leg_front", "hip_front", false, "foot_front", false);
  sk.bonePair("leg_rear", "hip_rear", false, "foot_rear", false);
  // The whole depth: all four legs stand (at half, the default, the rear legs' group is locked
  // under the seat and the front legs become stubs; docs/results.md, "The whole depth").
  writeScene(out, "board-chair", "board", board, "chair", chair, sk, 1.0);
}

// 20-sided cylinder (42 vertices) -> toy in T-pose: body, head, hat, arms, legs (246 vertices).
// Skeleton: body, arms, legs; 2 virtual hip bones.
static void cylinderToy(const fs::path& out) {
  Mesh cyl{cylinder("cylinder", {0, 0, 0}, {0, 0.6, 0}, 0.15, 20)};

  Mesh toy{cylinder("body", {0, 0.125, 0}, {0, 0.375, 0}, 0.075, 20),
           cylinder("head", {0, 0.37, 0}, {0, 0.485, 0}, 0.055, 20),
           cylinder("hat", {0, 0.48, 0}, {0, 0.535, 0}, 0.04, 12)};
  addPair(toy, cylinder("arm.L", {0.07, 0.345, 0}, {0.22, 0.345, 0}, 0.02, 16));
  addPair(toy, cylinder("leg.L", {0.0375, 0, 0}, {0.0375, 0.13, 0}, 0.025, 16));

  Skeleton sk;
  sk.root = "pelvis";
  sk.central("pelvis", {0, 0.15, 0});
  sk.central("chest", {0.008, 0.345, 0});  // off the sagittal plane
  sk.pair("hand", {0.21, 0.345, 0}, {-0.2, 0.35, 0.004});
  sk.pair("hip", {0.0375, 0.13, 0}, {-0.03, 0.133, 0});
  sk.pair("foot", {0.0375, 0.015, 0}, {-0.045, 0.02, 0.005});
  sk.bone("body", "pelvis", "chest", false);
  sk.bonePair("arm", "chest", true, "hand", false);
  sk.bonePair("hips", "pelvis", true, "hip", true);
  sk.bonePair("leg", "hip", false, "foot", false);
  // The whole depth: two clean arms (at half, sheets with a curled lobe under each;
  // docs/results.md, "The whole depth").
  writeScene(out, "cylinder-toy", "cylinder", cyl, "toy", toy, sk, 1.0);
}

// Car of boxes with 40-sided wheels (842 vertices) -> T-pose robot of tessellated boxes (2226
// vertices). Skeleton: torso, head, upper/lower arms, upper/lower legs; virtual neck and hips.
static void carRobot(const fs::path& out) {
  Mesh car{tessBox("body", {0, 0.6, 0}, {0.9, 0.3, 2.0}, 7),
           tessBox("cabin", {0, 1.15, -0.2}, {0.8, 0.27, 1.1}, 6)};
  for (double z : {1.3, -1.3})
    addPair(car, cylinder(z > 0 ? "wheel_front.L" : "wheel_rear.L", {0.7, 0.34, z},
                          {0.95, 0.34, z}, 0.34, 40));

  Mesh robot{tessBox("pelvis", {0, 1.4, 0}, {0.42, 0.2, 0.32}, 5),
             tessBox("torso", {0, 2.05, 0}, {0.6, 0.5, 0.4}, 8),
             tessBox("neck", {0, 2.6, 0}, {0.13, 0.1, 0.13}, 1),
             tessBox("head", {0, 2.86, 0}, {0.24, 0.22, 0.24}, 5)};
  addPair(robot, tessBox("shoulder.L", {0.69, 2.35, 0}, {0.19, 0.2, 0.3}, 5));
  addPair(robot, tessBox("upper_arm.L", {1.025, 2.35, 0}, {0.225, 0.16, 0.19}, 4));
  addPair(robot, tessBox("forearm.L", {1.4, 2.35, 0}, {0.2, 0.15, 0.18}, 4));
  addPair(robot, tessBox("hand.L", {1.685, 2.35, 0}, {0.115, 0.07, 0.14}, 3));
  addPair(robot, tessBox("thigh.L", {0.25, 0.975, 0}, {0.17, 0.275, 0.21}, 5));
  addPair(robot, tessBox("shin.L", {0.25, 0.435, 0}, {0.16, 0.285, 0.19}, 5));
  addPair(robot, tessBox("foot.L", {0.25, 0.09, 0.08}, {0.17, 0.09, 0.3}, 3));

  Skeleton sk;
  sk.root = "pelvis";
  sk.central("pelvis", {0, 1.4, 0});
  sk.central("chest", {0, 2.35, 0});
  sk.central("head_base", {0, 2.66, 0});
  sk.central("head_top", {0.01, 3.03, 0});  // off the sagittal plane
  sk.pair("elbow", {1.22, 2.35, 0}, {-1.21, 2.36, 0.008});
  sk.pair("hand", {1.72, 2.35, 0}, {-1.735, 2.34, -0.005});
  sk.pair("hip", {0.25, 1.25, 0}, {-0.235, 1.26, 0});
  sk.pair("knee", {0.25, 0.71, 0}, {-0.26, 0.72, 0.012});
  sk.pair("ankle", {0.25, 0.14, 0}, {-0.245, 0.13, 0.01});
  sk.bone("torso", "pelvis", "chest", false);
  sk.bone("neck", "chest", "head_base", true);
  sk.bone("head", "head_base", "head_top", false);
  sk.bonePair("upper_arm", "chest", true, "elbow", false);
  sk.bonePair("forearm", "elbow", false, "hand", false);
  sk.bonePair("hips", "pelvis", true, "hip", true);
  sk.bonePair("thigh", "hip", false, "knee", false);
  sk.bonePair("shin", "knee", false, "ankle", false);
  writeScene(out, "car-robot", "car", car, "robot", robot, sk);
}

// Real assets shipped with Debian's assimp-testmodels: the milk truck -> a CMU mocap skeleton.
// The truck is long along X and symmetric about Z = 0, while the CMU figure's left is +X:
// the figure is turned by -90 degrees about Y (its left, +X, goes to +Z) and the sagittal
// plane's normal is +Z, so that the positive side stays the figure's left.
static void truckHumanoid(const fs::path& out) {
  writeAssetScene(out, {{"name", "truck-humanoid"},
                        {"source", "/usr/share/assimp/models/glTF/CesiumMilkTruck/CesiumMilkTruck.gltf"},
                        {"target",
                         {{"skeleton", "/usr/share/assimp/models/BVH/01_01.bvh"},
                          {"max_bones", 10},
                          {"rotate_deg", {0, -90, 0}}}},
                        {"symmetry_plane", {{"normal", {0, 0, 1}}}}});
}

// More real assets of assimp-testmodels, with the robust inside test (their meshes are open):
// the MilkShape jeep -> the rigged DirectX figure BCN_Epileptic (its skin's bones), and the
// MilkShape toy Wuson -> the boxing BVH skeleton. Both models are long along Z, symmetric about
// X = 0 and Y up, as the figures are: no turn, the default sagittal plane.
static void jeepHumanoid(const fs::path& out) {
  writeAssetScene(out, {{"name", "jeep-humanoid"},
                        {"source", "/usr/share/assimp/models/MS3D/jeep1.ms3d"},
                        {"target", {{"skeleton", "/usr/share/assimp/models/X/BCN_Epileptic.X"}, {"max_bones", 10}}}});
}

static void wusonBoxer(const fs::path& out) {
  writeAssetScene(out, {{"name", "wuson-boxer"},
                        {"source", "/usr/share/assimp/models/MS3D/Wuson.ms3d"},
                        {"target", {{"skeleton", "/usr/share/assimp/models/BVH/Boxing_Toes.bvh"}, {"max_bones", 10}}}});
}

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_scenes OUTDIR\n");
    return 2;
  }
  fs::path out = argv[1];
  boardChair(out);
  cylinderToy(out);
  carRobot(out);
  truckHumanoid(out);
  jeepHumanoid(out);
  wusonBoxer(out);
  return 0;
}
