// What the two aiming solvers share (aim.cpp: 4 links, exact; aim_long.cpp: 2n >= 6 links, Gauss-Newton from
// seeds): the criteria's costs, the whole-turn fit into the joint limits, the capsule-sphere clearance, the
// angle between two unit vectors and the write of one batch row.  Internal: not installed.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "search_common.hpp"
#include "snakeik/geometry.hpp"
#include "snakeik/aim.hpp"

namespace snakeik {
namespace aim {
namespace detail {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;
inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr double kClearanceTieWeight = 1e-6;  // mm per rad, as the position solver's _CLEARANCE_TIE_WEIGHT
inline constexpr double kLimitsTieWeight = 1e-9;     // as _LIMITS_TIE_WEIGHT
inline constexpr double kLimitSnapRad = 1e-9;        // LIMIT_ROUNDING_RAD: this far outside a limit goes onto it

inline double wrap(double a) noexcept { return a - kTwoPi * std::floor((a + kPi) / kTwoPi); }
inline double clampd(double v, double lo, double hi) noexcept { return v < lo ? lo : (v > hi ? hi : v); }

// The angle between unit vectors a and b, rad (atan2 of |a x b| and a . b: accurate at 0 and pi).
inline double angle_between(const double* a, const double* b) noexcept {
    const double cx = a[1] * b[2] - a[2] * b[1], cy = a[2] * b[0] - a[0] * b[2], cz = a[0] * b[1] - a[1] * b[0];
    return std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
}

// Brings q (n) into [lower, upper] by whole turns (an angle at most kLimitSnapRad outside goes onto the bound);
// false where some angle has no equivalent inside.
inline bool fit_joints(const double* lower, const double* upper, int n, double* q) noexcept {
    for (int i = 0; i < n; ++i) {
        const double lo = lower[i], hi = upper[i];
        double v = q[i];
        if (v < lo || v > hi) {
            if (v < lo && lo - v <= kLimitSnapRad) {
                v = lo;
            } else if (v > hi && v - hi <= kLimitSnapRad) {
                v = hi;
            } else {
                v = lo + (v - lo) - kTwoPi * std::floor((v - lo) / kTwoPi);
                if (v > hi) return false;
            }
        }
        q[i] = v;
    }
    return true;
}

// Criterion "closest"'s squared distance: sum wrap(q - ref)^2 + ((s - s_ref) / scale)^2.
inline double pose_distance_sq(const double* q, const double* ref, int n, double s, double s_ref,
                               double scale) noexcept {
    double d = 0;
    for (int i = 0; i < n; ++i) {
        const double e = wrap(q[i] - ref[i]);
        d += e * e;
    }
    const double ds = (s - s_ref) / scale;
    return d + ds * ds;
}

// Criterion "limits": normalised squared distance from the middle of every finite joint range.
inline double limits_cost(const double* lower, const double* upper, int n, const double* q) noexcept {
    double c = 0;
    for (int i = 0; i < n; ++i) {
        const double lo = lower[i], hi = upper[i];
        if (!(std::isfinite(lo) && std::isfinite(hi))) continue;
        const double half = std::max(0.5 * (hi - lo), 1e-12);
        const double z = (q[i] - 0.5 * (lo + hi)) / half;
        c += z * z;
    }
    return c;
}

// Whether opt has spheres or meshes.
inline bool has_obstacles(const AimOptions& opt) noexcept {
    return opt.spheres > 0 || (opt.meshes != nullptr && opt.meshes->count > 0);
}

// The smallest signed clearance between the link capsules (segments pts[i] -> pts[i + 1], i < links, radius
// opt.link_radius) and opt's spheres (exact) and meshes (their fields' lower bounds where given), mm; +inf
// without obstacles (redundancy.min_clearance).
inline double capsule_clearance(const double* pts, int links, const AimOptions& opt) noexcept {
    double best = kInf;
    if (opt.meshes != nullptr && opt.meshes->count > 0)
        best = mesh_min_clearance(*opt.meshes, pts, static_cast<std::size_t>(links + 1), opt.link_radius);
    return std::min(best, capsule_sphere_min_clearance(pts, static_cast<std::size_t>(links), opt.spheres,
                                                       opt.centers, opt.radii, opt.link_radius));
}

// The cost a criterion minimises, from the pose's squared distance to the reference, its limits cost and its
// clearance (mm).
inline double criterion_cost(Criterion c, double dist_sq, double limits, double clearance) noexcept {
    if (c == Criterion::Clearance) return -clearance + kClearanceTieWeight * std::sqrt(dist_sq);
    if (c == Criterion::Limits) return limits + kLimitsTieWeight * std::sqrt(dist_sq);
    return dist_sq;
}

// Writes answer `a` (AimAnswer or AimLongAnswer: n joint angles) into row i of the batch outputs.
template <class Answer>
inline void write_row(const AimBatchIO& io, std::size_t i, std::size_t n, const Answer& a) noexcept {
    for (std::size_t k = 0; k < n; ++k) io.q[n * i + k] = a.q[k];
    io.s[i] = a.s;
    for (int k = 0; k < 3; ++k) {
        io.tip[3 * i + k] = a.tip[k];
        io.axis[3 * i + k] = a.axis[k];
    }
    io.error_mm[i] = a.error_mm;
    io.error_rad[i] = a.error_rad;
    io.clearance_mm[i] = a.clearance_mm;
    io.solutions[i] = a.solutions;
    io.status[i] = static_cast<signed char>(a.status);
}

}  // namespace detail
}  // namespace aim
}  // namespace snakeik
