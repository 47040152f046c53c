// Small helpers shared by the tests: temporary folders and files, running the CLI.
#pragma once

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

namespace testutil {

inline std::filesystem::path tempDir(const std::string& tag) {
    static std::mt19937_64 rng(std::random_device{}());
    auto p = std::filesystem::temp_directory_path() / ("transformable-" + tag + "-" + std::to_string(rng()));
    std::filesystem::create_directories(p);
    return p;
}

inline void writeFile(const std::filesystem::path& p, const std::string& text) {
    std::ofstream out(p, std::ios::binary);
    out << text;
}

inline std::string readFile(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

struct Run {
    int status = -1;
    std::string out;  // stdout
    std::string err;  // stderr
};

// Runs a shell command line, capturing stdout and stderr.
inline Run run(const std::string& command) {
    const auto dir = tempDir("run");
    const std::string cmd = command + " >" + (dir / "out").string() + " 2>" + (dir / "err").string();
    const int rc = std::system(cmd.c_str());
    Run r;
    r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
    r.out = readFile(dir / "out");
    r.err = readFile(dir / "err");
    std::filesystem::remove_all(dir);
    return r;
}

}  // namespace testutil
