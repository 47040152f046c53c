// The batch and summarize verbs.
#include "Commands.h"

#include "transformable/Choices.h"

#include "transformable/Error.h"
#include "transformable/Pipeline.h"
#include "transformable/Prepare.h"
#include "transformable/Animate.h"
#include "transformable/ExtractParts.h"
#include "transformable/io/GltfIO.h"
#include "transformable/Segment.h"
#include "transformable/Version.h"
#include "transformable/Volume.h"
#include "transformable/Voxelize.h"
#include "transformable/io/MeshIO.h"
#include "transformable/io/SceneIO.h"
#include "transformable/io/SkeletonIO.h"

#include <CLI/CLI.hpp>
#include <tbb/global_control.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <stdexcept>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace tf = transformable;
using nlohmann::json;


namespace transformable::cli {

namespace {

// --shard I/N, as (I, N); (0, 1) when empty.
std::pair<long long, long long> parseShard(const std::string& shard) {
    long long index = 0, count = 1;
    if (shard.empty()) return {index, count};
    const size_t slash = shard.find('/');
    try {
        if (slash == std::string::npos) throw std::invalid_argument("no slash");
        index = std::stoll(shard.substr(0, slash));
        count = std::stoll(shard.substr(slash + 1));
    } catch (const std::exception&) {
        throw tf::InputError("", "--shard: expected I/N, got '" + shard + "'");
    }
    if (count < 1 || index < 0 || index >= count) throw tf::InputError("", "--shard: need 0 <= I < N, got '" + shard + "'");
    return {index, count};
}

struct Job {
    SegmentArgs args;
    bool plan = true;
    std::string name;
};

// One key of a job's "options" (InputError naming `at` in the manifest otherwise).
void applyJobOption(Job& job, const std::string& key, const json& v, const std::string& manifestPath, const std::string& at) {
    auto integer = [&] {
        if (!v.is_number_integer()) throw tf::InputError(manifestPath, at + ": expected an integer");
        return v.get<long long>();
    };
    auto text = [&] {
        if (!v.is_string()) throw tf::InputError(manifestPath, at + ": expected a string");
        return v.get<std::string>();
    };
    // A named choice (Choices.h), checked here so that a bad name fails the manifest.
    auto named = [&](auto parse) {
        const std::string name = text();
        try {
            parse(name);
        } catch (const std::invalid_argument& e) {
            throw tf::InputError(manifestPath, at + ": " + e.what());
        }
        return name;
    };
    SegmentArgs& a = job.args;
    if (key == "seed") a.seed = integer();
    else if (key == "iterations") a.iterations = integer();
    else if (key == "resolution") {
        if (v.is_string() && v.get<std::string>() == "auto") a.resolutionAuto = true;
        else if (v.is_string()) throw tf::InputError(manifestPath, at + ": expected an integer or \"auto\"");
        else a.resolution = integer();
    }
    else if (key == "threads") a.threads = int(integer());
    else if (key == "volume") a.volume = named(tf::parseVolumeMode);
    else if (key == "method") a.method = named(tf::parseSegmentMethod);
    else if (key == "without") a.without = text();
    else if (key == "sites") a.sites = named(tf::parseSiteKind);
    else if (key == "refine") a.refine = named(tf::parseRefinePreset);
    else if (key == "weights") a.weights = named(tf::parseWeightProfile);
    else if (key == "max_memory") a.maxMemory = text();
    else if (key == "redesigns") {
        const long long n = integer();
        if (n < 0 || n > 100) throw tf::InputError(manifestPath, at + ": must be from 0 to 100");
        a.redesigns = int(n);
    }
    else if (key == "placement_variant") {
        const long long k = integer();
        if (k < 0) throw tf::InputError(manifestPath, at + ": must be 0 or more");
        a.placementVariant = k;
    }
    else if (key == "unlock_tries") {
        const long long n = integer();
        if (n < 0 || n > 1000) throw tf::InputError(manifestPath, at + ": must be from 0 to 1000");
        a.unlockTries = int(n);
    }
    else if (key == "target_scale") {
        if (v.is_string() && v.get<std::string>() == "fit") a.targetScaleFit = true;
        else if (!v.is_number() || !(v.get<double>() >= 0.01 && v.get<double>() <= 100.0))
            throw tf::InputError(manifestPath, at + ": expected a number from 0.01 to 100 or \"fit\"");
        else a.targetScale = v.get<double>();
    }
    else if (key == "time_limit") {
        if (!v.is_number()) throw tf::InputError(manifestPath, at + ": expected a number");
        a.timeLimit = v.get<double>();
    } else throw tf::InputError(manifestPath, at + ": unknown option");
}

// Every job of the manifest, validated before any runs.
std::vector<Job> readJobs(const std::string& manifestPath, const std::string& outDir) {
    namespace fs = std::filesystem;
    const json manifest = readJsonFile(manifestPath);
    if (!manifest.is_object() || !manifest.contains("jobs") || !manifest["jobs"].is_array())
        throw tf::InputError(manifestPath, "expected {\"jobs\": [...]}");
    const fs::path base = fs::absolute(fs::path(manifestPath)).parent_path();
    std::vector<Job> jobs;
    const json& list = manifest["jobs"];
    for (size_t k = 0; k < list.size(); ++k) {
        const std::string where = "jobs[" + std::to_string(k) + "]";
        const json& j = list[k];
        if (!j.is_object() || !j.contains("scene") || !j["scene"].is_string() || !j.contains("out") || !j["out"].is_string())
            throw tf::InputError(manifestPath, where + ": needs \"scene\" and \"out\" strings");
        for (auto it = j.begin(); it != j.end(); ++it)
            if (it.key() != "scene" && it.key() != "out" && it.key() != "options" && it.key() != "verb")
                throw tf::InputError(manifestPath, where + "." + it.key() + ": unknown key");
        Job job;
        job.name = j["out"].get<std::string>();
        if (job.name.empty() || job.name.find('/') != std::string::npos || job.name == "." || job.name == "..")
            throw tf::InputError(manifestPath, where + ".out: must be a plain folder name");
        const fs::path scene(j["scene"].get<std::string>());
        job.args.scene = (scene.is_absolute() ? scene : base / scene).lexically_normal().string();
        job.args.out = (fs::path(outDir) / job.name).string();
        job.args.quiet = true;
        job.args.force = true;
        const std::string verb = j.value("verb", "run");
        if (verb != "run" && verb != "segment") throw tf::InputError(manifestPath, where + ".verb: must be \"run\" or \"segment\"");
        job.plan = verb == "run";
        if (j.contains("options")) {
            const json& o = j["options"];
            if (!o.is_object()) throw tf::InputError(manifestPath, where + ".options: expected an object");
            for (auto it = o.begin(); it != o.end(); ++it)
                applyJobOption(job, it.key(), it.value(), manifestPath, where + ".options." + it.key());
        }
        jobs.push_back(job);
    }
    return jobs;
}

// Whether a job's report.json is there and complete (a half-written one is not).
bool jobComplete(const Job& job) {
    namespace fs = std::filesystem;
    const fs::path report = fs::path(job.args.out) / "report.json";
    if (!fs::exists(report)) return false;
    try {
        const json j = readJsonFile(report.string());
        return j.contains("objective") && (!job.plan || j.contains("check"));
    } catch (const tf::InputError&) {  // a half-written report: run the job again
        return false;
    }
}

// Runs one job; its exit status, its error printed.
int runJob(const Job& job, int argc, char** argv) {
    try {
        return runSegment(job.args, argc, argv, job.plan);
    } catch (const tf::Error& e) {
        std::cerr << "transformable: error: " << (e.file().empty() ? "" : e.file() + ": ") << e.what() << std::endl;
        return dynamic_cast<const tf::InputError*>(&e) ? 2 : 1;
    } catch (const std::exception& e) {
        std::cerr << "transformable: error: " << job.name << ": " << e.what() << std::endl;
        return 1;
    }
}

}  // namespace

// `batch MANIFEST --out DIR`: runs the jobs of shard I of N, each into DIR/<out>; a job whose
// report.json is already complete is skipped (so a rerun resumes), and a failed job does not
// stop the others.
int runBatch(const std::string& manifestPath, const std::string& outDir, const std::string& shard, bool quiet, int argc,
             char** argv) {
    namespace fs = std::filesystem;
    const auto [index, count] = parseShard(shard);
    const std::vector<Job> jobs = readJobs(manifestPath, outDir);
    fs::create_directories(outDir);
    size_t ran = 0, skipped = 0, failed = 0;
    for (size_t k = 0; k < jobs.size(); ++k) {
        if (static_cast<long long>(k) % count != index) continue;
        const Job& job = jobs[k];
        if (jobComplete(job)) {
            ++skipped;
            if (!quiet) std::cerr << "batch: " << job.name << ": complete, skipped" << std::endl;
            continue;
        }
        if (gInterrupted) return 130;
        const int status = runJob(job, argc, argv);
        if (status == 130) return 130;
        ++ran;
        // A run whose check found collisions (1) has written its results, and `summarize` shows
        // why; but it did not make a collision-free design, so the job failed.
        const bool written = fs::exists(fs::path(job.args.out) / "report.json");
        if (status != 0) ++failed;
        if (!quiet)
            std::cerr << "batch: " << job.name << ": "
                      << (status == 0 ? "done" : written ? "failed: the check found collisions (its results are written)" : "failed")
                      << std::endl;
    }
    if (!quiet) std::cerr << "batch: " << ran << " run, " << skipped << " skipped, " << failed << " failed" << std::endl;
    return failed ? 1 : 0;
}

// `summarize DIR...`: one row per report.json found in DIR or in its subfolders.
int runSummarize(const std::vector<std::string>& dirs, const std::string& format) {
    namespace fs = std::filesystem;
    std::vector<std::pair<std::string, json>> rows;
    auto add = [&](const fs::path& folder) {
        const fs::path p = folder / "report.json";
        if (!fs::is_regular_file(p)) return false;
        rows.push_back({folder.filename().string(), readJsonFile(p.string())});
        return true;
    };
    for (const std::string& d : dirs) {
        if (!fs::is_directory(d)) throw tf::InputError(d, "not a folder");
        if (add(fs::path(d))) continue;
        std::vector<fs::path> subs;
        for (const auto& e : fs::directory_iterator(d))
            if (e.is_directory()) subs.push_back(e.path());
        std::sort(subs.begin(), subs.end());
        for (const auto& s : subs) add(s);
    }
    const std::vector<std::pair<std::string, std::vector<std::string>>> columns = {
        {"run", {}},
        {"scene", {"scene", "name"}},
        {"method", {"segmentation", "method"}},
        {"volume", {"segmentation", "volume"}},
        {"seed", {"options", "seed"}},
        {"resolution", {"options", "resolution"}},
        {"without", {"options", "without"}},
        {"iterations", {"segmentation", "iterations"}},
        {"Q1", {"objective", "Q1"}},
        {"Q2", {"objective", "Q2"}},
        {"Q3", {"objective", "Q3"}},
        {"Q4", {"objective", "Q4"}},
        {"Q5", {"objective", "Q5"}},
        {"Q6", {"objective", "Q6"}},
        {"total", {"objective", "total"}},
        {"initial_energy", {"segmentation", "initial_energy"}},
        {"target_iou", {"quality", "target_iou"}},
        {"self_collision_fraction", {"quality", "self_collision_fraction"}},
        {"parts_volume_fraction", {"quality", "parts_volume_fraction"}},
        {"refine", {"refinement", "method"}},
        {"end_pose_overlap_fraction", {"quality", "end_pose_overlap_fraction"}},
        {"target_precision", {"quality", "target_precision"}},
        {"target_recall", {"quality", "target_recall"}},
        {"silhouette_front", {"quality", "silhouette_iou", "front"}},
        {"silhouette_side", {"quality", "silhouette_iou", "side"}},
        {"silhouette_top", {"quality", "silhouette_iou", "top"}},
        {"source_surface_kept", {"quality", "source_surface_kept"}},
        {"largest_part_fraction", {"quality", "largest_part_fraction"}},
        {"components_per_part", {"quality", "components_per_part"}},
        {"assemblable", {"quality", "assemblable"}},
        {"source_area_lost", {"inputs", "source", "fidelity", "area_lost_fraction"}},
        {"source_thin_lost", {"inputs", "source", "fidelity", "thin_lost_fraction"}},
        {"target_thin_lost", {"inputs", "target", "fidelity", "thin_lost_fraction"}},
        {"seconds_per_iteration", {"segmentation", "seconds_per_iteration"}},
        {"groups", {"planning", "groups"}},
        {"level2_seconds", {"planning", "level2_seconds"}},
        {"collision_free", {"check", "collision_free"}},
        {"in_path_collisions", {"check", "in_path_collisions"}},
    };
    auto cell = [](const json& report, const std::vector<std::string>& path) {
        const json* v = &report;
        for (const auto& k : path) {
            if (!v->is_object() || !v->contains(k)) return std::string();
            v = &(*v)[k];
        }
        if (v->is_string()) return v->get<std::string>();
        if (v->is_number_float()) return csvNumber(v->get<double>());
        return v->dump();
    };
    const bool md = format == "md";
    std::string header, rule;
    for (size_t c = 0; c < columns.size(); ++c) {
        header += (md ? "| " : (c ? "," : "")) + columns[c].first + (md ? " " : "");
        rule += md ? "|---" : "";
    }
    std::cout << header << (md ? "|" : "") << "\n";
    if (md) std::cout << rule << "|\n";
    for (const auto& row : rows) {
        std::string line;
        for (size_t c = 0; c < columns.size(); ++c) {
            std::string v = c == 0 ? row.first : cell(row.second, columns[c].second);
            if (!md && (v.find(',') != std::string::npos || v.find('"') != std::string::npos)) {
                std::string q = "\"";
                for (char ch : v) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
                v = q + "\"";
            }
            line += (md ? "| " : (c ? "," : "")) + v + (md ? " " : "");
        }
        std::cout << line << (md ? "|" : "") << "\n";
    }
    if (rows.empty()) throw tf::InputError(dirs.front(), "no report.json found");
    return 0;
}

}  // namespace transformable::cli
