// The exact IK closest to a reference by whichever core solver answers a module -- the IK of the teleoperation
// tick (teleop.cpp) and of the follow-the-lead step (follow.cpp): 2/4 links on full-turn ranges
// (solve_short_closest), 2/4 links with a criterion, samples or narrower ranges (solve_short_search), 2n
// links (solve_long_closest, any joint ranges).  A 2/4-link reference is reduced by whole turns as Python's
// snakeik.ik.exact.options.reduce_reference does (the 2n-link solver wraps its own).  Internal: not installed.
#pragma once

#include <algorithm>
#include <cmath>

#include "branch_inline.hpp"
#include "snakeik/exact_long.hpp"
#include "snakeik/exact_search.hpp"
#include "snakeik/exact_short.hpp"

namespace snakeik {
namespace detail {

// The solvers, numbered as TeleopSolver and FollowSolver number them.
enum class ClosestKind : int { ShortClosest = 0, ShortSearch = 1, LongClosest = 2 };

// Point p (3, world) in the frame T (row-major 4x4, world <- frame): R^T (p - o) into x.
inline void point_in_frame(const double* T, const double* p, double* x) noexcept {
    const double dx = p[0] - T[3], dy = p[1] - T[7], dz = p[2] - T[11];
    for (int j = 0; j < 3; ++j) x[j] = dx * T[0 + j] + dy * T[4 + j] + dz * T[8 + j];
}

// Grows a search's scratch memory before a loop starts, so that no later solve allocates: a near and a far
// target (ShortSearch only).
inline void grow_search_work(const ShortModel& sm, const ShortLimits& lim, const SearchOptions& opt,
                             SearchWork& work) noexcept {
    const double ref[4] = {0, 0, 0, 0};
    double p[3] = {0.5 * sm.scale, 0.1 * sm.scale, 0.2 * sm.scale};
    (void)solve_short_search(sm, lim, p, ref, opt, work);
    p[0] = 3.0 * sm.scale;
    (void)solve_short_search(sm, lim, p, ref, opt, work);
}

// One solve of target p (3, the module's base frame) closest to `ref` (n joint angles): q_out (n), the tip
// error (mm) and the status.  `opt`: tolerance, and for ShortSearch the criterion and samples (tracking on);
// `bounded`: LongOptions::bounded, SearchOptions::bounded (the teleoperation tick).
inline void closest_ik(ClosestKind kind, const ShortModel& sm, const ShortLimits& lim, const LongModel& lm,
                       SearchWork& work, const SearchOptions& opt, int long_steps, int n, const double* p,
                       const double* ref, double* q_out, double& err, Status& status, bool bounded = false) noexcept {
    if (kind == ClosestKind::LongClosest) {
        ClosestOptions o;
        o.tol_mm = opt.tol_mm;
        double q[kMaxLongLinks];
        const LongAnswer a = solve_long_closest(lm, p, ref, o, q, long_steps, bounded);
        std::copy(q, q + n, q_out);
        err = a.error_mm;
        status = a.status;
        return;
    }
    double r[4];
    for (int i = 0; i < n; ++i) {
        const double lo = sm.ref_lo[i], hi = sm.ref_hi[i];
        r[i] = ref[i] > hi   ? ref[i] - exact::kTwoPi * std::ceil((ref[i] - hi) / exact::kTwoPi)
               : ref[i] < lo ? ref[i] + exact::kTwoPi * std::ceil((lo - ref[i]) / exact::kTwoPi)
                             : ref[i];
    }
    ShortAnswer a;
    if (kind == ClosestKind::ShortClosest) {
        ClosestOptions o;
        o.tol_mm = opt.tol_mm;
        o.tracking = true;
        a = solve_short_closest(sm, p, r, o);
    } else {
        SearchOptions o = opt;
        o.tracking = true;
        o.bounded = bounded;
        a = solve_short_search(sm, lim, p, r, o, work);
    }
    std::copy(a.q, a.q + n, q_out);
    err = a.error_mm;
    status = a.status;
}

}  // namespace detail
}  // namespace snakeik
