#include "JsonUtil.h"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <iterator>
#include <sstream>

namespace transformable::internal {

json parseJson(const std::string& text, const std::string& file) {
    try {
        return json::parse(text);
    } catch (const json::parse_error& e) {
        // Byte offset -> line and column (1-based).
        const size_t at = std::min<size_t>(e.byte > 0 ? e.byte - 1 : 0, text.size());
        size_t line = 1, column = 1;
        for (size_t i = 0; i < at; ++i) {
            if (text[i] == '\n') {
                ++line;
                column = 1;
            } else {
                ++column;
            }
        }
        std::string msg = e.what();
        const size_t p = msg.find("parse error");
        if (p != std::string::npos) {
            const size_t colon = msg.find(": ", p);
            if (colon != std::string::npos) msg = msg.substr(colon + 2);
        }
        if (text.empty()) msg = "file is empty";
        throw InputError(file, "invalid JSON at line " + std::to_string(line) + ", column " +
                                   std::to_string(column) + ": " + msg);
    } catch (const json::exception& e) {
        // Found by fuzzing: a number too large for a double ("7e308") is out_of_range, not a parse error.
        std::string msg = e.what();
        const size_t close = msg.find("] ");
        if (close != std::string::npos) msg = msg.substr(close + 2);
        throw InputError(file, "invalid JSON: " + msg);
    }
}

json parseJson(std::istream& in, const std::string& file) {
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) throw InputError(file, "cannot read");
    return parseJson(text, file);
}

json readJsonFile(const std::string& path, const std::string& missing) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, missing);
    return parseJson(in, path);
}

void writeText(const std::string& path, const std::string& text) {
    std::ofstream out(path, std::ios::binary);
    out << text;
    if (!out) throw RuntimeFailure(path, "write failed");
}

std::string csvNumber(double v) {
    std::ostringstream s;
    s << std::setprecision(9) << v;
    return s.str();
}

json vec(const Vec3& v) { return json::array({v.x, v.y, v.z}); }

JsonObject::JsonObject(const json& value, std::string path, std::string file)
    : value_(value), path_(std::move(path)), file_(std::move(file)) {
    if (!value_.is_object())
        throw InputError(file_, (path_.empty() ? std::string("document") : path_) +
                                    ": expected an object, got " + value_.type_name());
}

void JsonObject::fail(const std::string& keyPath, const std::string& what) const {
    throw InputError(file_, keyPath + ": " + what);
}

std::string JsonObject::keyPath(const char* key) const { return path_.empty() ? key : path_ + "." + key; }

void JsonObject::allowOnly(std::initializer_list<const char*> allowed) const {
    for (auto it = value_.begin(); it != value_.end(); ++it) {
        bool ok = false;
        for (const char* a : allowed) ok = ok || it.key() == a;
        if (!ok) {
            std::string list;
            for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
            fail(keyPath(it.key().c_str()), "unknown key (allowed here: " + list + ")");
        }
    }
}

bool JsonObject::has(const char* key) const { return value_.contains(key) && !value_.at(key).is_null(); }

const json& JsonObject::at(const char* key) const {
    if (!has(key)) fail(keyPath(key), "required key is missing");
    return value_.at(key);
}

JsonObject JsonObject::object(const char* key) const { return JsonObject(at(key), keyPath(key), file_); }

double toNumber(const json& v, const std::string& keyPath, const std::string& file) {
    if (!v.is_number()) throw InputError(file, keyPath + ": expected a number, got " + std::string(v.type_name()));
    const double d = v.get<double>();
    if (!std::isfinite(d)) throw InputError(file, keyPath + ": must be finite");
    return d;
}

Vec3 toVec3(const json& v, const std::string& keyPath, const std::string& file) {
    if (!v.is_array() || v.size() != 3)
        throw InputError(file, keyPath + ": expected an array of 3 numbers, got " +
                                   (v.is_array() ? "an array of " + std::to_string(v.size()) : std::string(v.type_name())));
    return Vec3(toNumber(v[0], keyPath + "[0]", file), toNumber(v[1], keyPath + "[1]", file),
                toNumber(v[2], keyPath + "[2]", file));
}

double JsonObject::number(const char* key, double fallback) const {
    return has(key) ? toNumber(value_.at(key), keyPath(key), file_) : fallback;
}

double JsonObject::number(const char* key) const { return toNumber(at(key), keyPath(key), file_); }

long long JsonObject::integer(const char* key, long long fallback, long long lo, long long hi) const {
    if (!has(key)) return fallback;
    const json& v = value_.at(key);
    long long r = 0;
    if (v.is_number_integer()) {
        r = v.is_number_unsigned() && v.get<unsigned long long>() > (unsigned long long)(hi) ? hi + 1 : v.get<long long>();
    } else if (v.is_number_float() && std::isfinite(v.get<double>()) && v.get<double>() == std::floor(v.get<double>()) &&
               std::abs(v.get<double>()) < 9e18) {
        r = static_cast<long long>(v.get<double>());
    } else {
        fail(keyPath(key), std::string("expected an integer, got ") + (v.is_number() ? "a fraction" : v.type_name()));
    }
    if (r < lo || r > hi)
        fail(keyPath(key), "must be between " + std::to_string(lo) + " and " + std::to_string(hi) + ", got " + v.dump());
    return r;
}

std::string JsonObject::string(const char* key, const std::string& fallback) const {
    if (!has(key)) return fallback;
    const json& v = value_.at(key);
    if (!v.is_string()) fail(keyPath(key), std::string("expected a string, got ") + v.type_name());
    return v.get<std::string>();
}

std::string JsonObject::string(const char* key) const {
    at(key);
    return string(key, "");
}

bool JsonObject::boolean(const char* key, bool fallback) const {
    if (!has(key)) return fallback;
    const json& v = value_.at(key);
    if (!v.is_boolean()) fail(keyPath(key), std::string("expected true or false, got ") + v.type_name());
    return v.get<bool>();
}

Vec3 JsonObject::vec3(const char* key, const Vec3& fallback) const {
    return has(key) ? toVec3(value_.at(key), keyPath(key), file_) : fallback;
}

Vec3 JsonObject::vec3(const char* key) const { return toVec3(at(key), keyPath(key), file_); }

}  // namespace transformable::internal
