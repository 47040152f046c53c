// JsonUtil.h (internal): strict reading of JSON documents. Errors name the key path
// ("annealing.seed", "joints[3].position") and syntax errors give line and column.
#pragma once

#include "transformable/Error.h"
#include "transformable/Geometry.h"

#include <nlohmann/json.hpp>

#include <initializer_list>
#include <istream>
#include <string>

namespace transformable::internal {

using nlohmann::json;

// Parses `text`; a syntax error becomes InputError("file", "line L, column C: ...").
json parseJson(const std::string& text, const std::string& file);
json parseJson(std::istream& in, const std::string& file);
// Parses the JSON file at `path`; `missing` is the InputError's message when it cannot be opened.
json readJsonFile(const std::string& path, const std::string& missing = "no such file");
// Writes `text` to `path` (RuntimeFailure when the write fails).
void writeText(const std::string& path, const std::string& text);
// A number as report files and CSV hold it: 9 significant digits.
std::string csvNumber(double v);
// A point as report files hold it: [x, y, z].
json vec(const Vec3& v);

// A JSON object being read, with its key path for messages.
class JsonObject {
public:
    JsonObject(const json& value, std::string path, std::string file);

    // Throws for any key not in `allowed`.
    void allowOnly(std::initializer_list<const char*> allowed) const;
    bool has(const char* key) const;
    const json& at(const char* key) const;     // required
    std::string keyPath(const char* key) const;
    JsonObject object(const char* key) const;  // required object

    double number(const char* key, double fallback) const;
    double number(const char* key) const;
    long long integer(const char* key, long long fallback, long long lo, long long hi) const;
    std::string string(const char* key, const std::string& fallback) const;
    std::string string(const char* key) const;
    bool boolean(const char* key, bool fallback) const;
    Vec3 vec3(const char* key, const Vec3& fallback) const;
    Vec3 vec3(const char* key) const;

    [[noreturn]] void fail(const std::string& keyPath, const std::string& what) const;
    const std::string& file() const { return file_; }
    const std::string& path() const { return path_; }
    const json& value() const { return value_; }

private:
    const json& value_;
    std::string path_;
    std::string file_;
};

double toNumber(const json& v, const std::string& keyPath, const std::string& file);
Vec3 toVec3(const json& v, const std::string& keyPath, const std::string& file);

}  // namespace transformable::internal
