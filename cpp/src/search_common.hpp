// What the exact searches share (exact_short.cpp: criterion "closest" on full turns; exact_search.cpp: the
// other criteria, samples and joint limits; exact_long.cpp: the 2n-link solver): the constants of Python's
// snakeik.ik.exact.search that the 2/4-link ones rank by, the fold offsets, the fit of an angle into its
// joint range, and the small helpers of their costs and errors.  Internal: not installed.
#pragma once

#include <cmath>

#include "branch_inline.hpp"

namespace snakeik {
namespace exact {
namespace detail {

inline constexpr double kFullTurnSlackRad = 1e-12;  // FULL_TURN_SLACK_RAD
inline constexpr double kRefineMaxRad = 0.5;   // REFINE_MAX_RAD: largest theta1 step of the refinement (eq. 9)
inline constexpr double kGainMax = 1000.0;     // GAIN_MAX: |dq/dtheta1|^2 above which the one step is not trusted
inline constexpr double kRefineMinSq = 1e-12;  // REFINE_MIN_SQ
inline constexpr int kFoldSteps = 3;           // FOLD_STEPS
inline constexpr double kNotExact = 1e24;      // NOT_EXACT: added to the squared cost of a merely reached candidate
inline constexpr double kNotExactSelect = 1e12;  // the same in _select's (unsquared) cost

// FOLD_OFFSETS: -0.2 * 4^-k for k = 0..11, then +0.2 * 4^-k for k = 11..0 (rad).
inline constexpr int kFoldCount = 24;
constexpr double fold_offset(int i) noexcept {
    double v = 0.2;
    const int k = i < 12 ? i : 23 - i;
    for (int s = 0; s < k; ++s) v /= 4.0;
    return i < 12 ? -v : v;
}

// redundancy.fit_into_limits of one wrapped angle v (in [-pi, pi)): v itself inside [lo, hi], else the
// representative v + 2 pi k inside, or, where none is (a range narrower than a full turn), the one that leaves
// the range least.
inline double fit_into_range(double v, double lo, double hi) noexcept {
    if (!(v < lo || v > hi)) return v;
    double up = v + kTwoPi * std::ceil((lo - v) * kInvTwoPi);
    double down = v - kTwoPi * std::ceil((v - hi) * kInvTwoPi);
    if (up > hi && lo - (up - kTwoPi) < up - hi) up = up - kTwoPi;
    if (down < lo && down + kTwoPi - hi < lo - down) down = down + kTwoPi;
    return v < lo ? up : down;
}

inline double clamp_step(double s) noexcept {
    return s < -kRefineMaxRad ? -kRefineMaxRad : (s > kRefineMaxRad ? kRefineMaxRad : s);
}

// search._sq_dist: sum of wrap(theta - shift)^2 with rint, summed as numpy sums a row.
inline double sq_dist(const double* theta, const double* shift, int n) noexcept {
    double s = 0.0;
    for (int i = 0; i < n; ++i) {
        double d = theta[i] - shift[i];
        d = wrapped_for_square(d, d * kInvTwoPi);  // d -= nearbyint(d / 2 pi) 2 pi, then squared
        s = i == 0 ? d * d : s + d * d;
    }
    return s;
}

// |a - b| of two points without overflow for huge coordinates (solver._distance).
inline double distance3(const Vec3& a, double x, double y, double z) noexcept {
    const double d[3] = {a.x - x, a.y - y, a.z - z};
    const double e = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (std::isfinite(e)) return e;
    const double s = fmax(fmax(std::fabs(d[0]), std::fabs(d[1])), std::fabs(d[2]));
    const double u[3] = {d[0] / s, d[1] / s, d[2] / s};
    return s * std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
}

// geometry._segment_point_distance: |p - closest point of segment [a, b]| (a degenerate segment: |p - a|).
inline double segment_point_distance(const double* a, const double* b, const double* p, double eps) noexcept {
    const double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double denom = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
    const bool is_long = denom > eps * eps;
    double t = 0.0;
    if (is_long) {
        t = ((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1] + (p[2] - a[2]) * ab[2]) / denom;
        t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);  // clip(t, 0, 1)
    }
    const double d[3] = {p[0] - (a[0] + t * ab[0]), p[1] - (a[1] + t * ab[1]), p[2] - (a[2] + t * ab[2])};
    return std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

}  // namespace detail
}  // namespace exact
}  // namespace snakeik
