// Internal error type: every stage throws sgg::detail::Error with a status code
// from sgmgrasp.h; api.cpp turns it into the code and the per-handle message.
#pragma once

#include <stdexcept>
#include <string>

namespace sgg::detail {

// Mirrors enum sgg_status in include/sgmgrasp.h (kept in sync by a static_assert in api.cpp).
enum Status : int {
    kOk = 0,
    kInvalidArgument = -1,  // SGG_EINVAL: a config value or argument out of its range
    kOutOfMemory = -2,      // SGG_ENOMEM
    kIo = -3,               // SGG_EIO: a file or directory missing or unreadable
    kBadMesh = -4,          // SGG_EMESH: a mesh that is corrupt, empty or degenerate
    kBadState = -5,         // SGG_ESTATE: a call out of order (e.g. no sample generated yet)
    kNullPointer = -6,      // SGG_ENULL: a NULL handle or pointer
    kUnsupported = -7,      // SGG_EUNSUPPORTED
    kPhysics = -8,          // SGG_EPHYSICS: the simulation failed to settle or exploded
    kInternal = -99,        // SGG_EINTERNAL
};

class Error : public std::runtime_error {
public:
    Error(Status status, const std::string& message)
        : std::runtime_error(message), status_(status) {}
    Status status() const { return status_; }

private:
    Status status_;
};

// Throws kInvalidArgument naming the field and its allowed range unless lo <= v <= hi
// (NaN fails every comparison, so it is rejected too).
template <typename T>
inline void check_range(const char* field, T value, T lo, T hi) {
    if (!(value >= lo && value <= hi)) {
        throw Error(kInvalidArgument, std::string(field) + " = " + std::to_string(value) +
                                          " is out of range [" + std::to_string(lo) + ", " +
                                          std::to_string(hi) + "]");
    }
}

}  // namespace sgg::detail
