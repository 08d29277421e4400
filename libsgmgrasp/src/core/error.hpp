// Internal error type: every stage throws sgg::detail::Error with a status code
// from sgmgrasp.h; api.cpp turns it into the code and the per-handle message.
#pragma once

#include <charconv>
#include <stdexcept>
#include <string>
#include <type_traits>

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

// A number as a message shows it: integers in full, floating point values in the shortest
// form that reads back to the same value (1e-07, not 0.000000), independent of the locale.
template <typename T>
inline std::string format_number(T value) {
    if constexpr (std::is_floating_point_v<T>) {
        char buf[64];
        const auto r = std::to_chars(buf, buf + sizeof(buf), value);
        return r.ec == std::errc() ? std::string(buf, r.ptr) : std::to_string(value);
    } else {
        return std::to_string(value);
    }
}

// Throws kInvalidArgument naming the field and its allowed range unless lo <= v <= hi
// (NaN fails every comparison, so it is rejected too).
template <typename T>
inline void check_range(const char* field, T value, T lo, T hi) {
    if (!(value >= lo && value <= hi)) {
        throw Error(kInvalidArgument, std::string(field) + " = " + format_number(value) +
                                          " is out of range [" + format_number(lo) + ", " +
                                          format_number(hi) + "]");
    }
}

// One check_range per row of a stage's bounds list (SGG_SGM_BOUNDS and the like), for the
// fields of `params`, each named `prefix` + field: in a validator,
//   #define SGG_CHECK(field, lo, hi) SGG_CHECK_BOUND(p, "sgm.", field, lo, hi)
//   SGG_SGM_BOUNDS(SGG_CHECK)
#define SGG_CHECK_BOUND(params, prefix, field, lo, hi)                                          \
    check_range<decltype(params.field)>(prefix #field, params.field, decltype(params.field)(lo), \
                                        decltype(params.field)(hi));

}  // namespace sgg::detail
