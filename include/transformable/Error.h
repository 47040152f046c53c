// Error.h: the typed exceptions every stage throws.
//
// Misuse and bad input are exceptions; expected outcomes (a planner that times out, a
// check that finds a collision) are values in the stages' Result structs. `InputError`
// means the user's input is wrong (the CLI exits 2); `RuntimeFailure` means a run failed
// for another reason (exit 1). Both name the file they concern, or "" when there is none.
#pragma once

#include <stdexcept>
#include <string>

namespace transformable {

class Error : public std::runtime_error {
public:
    Error(std::string file, const std::string& what)
        : std::runtime_error(what), file_(std::move(file)) {}
    const std::string& file() const noexcept { return file_; }  // file concerned, or ""

private:
    std::string file_;
};

// Bad input: a missing, unreadable or malformed file, an impossible skeleton, an absurd
// option value. The message says what is wrong, without the file name.
class InputError : public Error {
public:
    using Error::Error;
};

// A run that could not finish for a reason other than bad input.
class RuntimeFailure : public Error {
public:
    using Error::Error;
};

}  // namespace transformable
