// Follow-the-lead (snakeik/follow.hpp): Python's snakeik.motion.follow module step, written once in C++.
#include "snakeik/follow.hpp"

#include <algorithm>
#include <cmath>

#include "closest_ik.hpp"
#include "snakeik/kinematics.hpp"

namespace snakeik {
namespace {

// The via-point's bisection steps along one path segment (at most: it stops where lo and hi are neighbouring
// doubles, after which a step changes neither).  Coordinates are mm of a path in a patient (far below 1e150 mm),
// so the gaps' squares cannot overflow.
constexpr int kBisections = 80;

}  // namespace

FollowLead::FollowLead(const FollowConfig& cfg, const ShortModel& model, const ShortLimits& limits,
                       FollowSolver kind)
    : cfg_(cfg), kind_(kind), short_(model), limits_(limits) {
    init();
    if (kind_ == FollowSolver::ShortSearch) {  // so that no step allocates
        SearchOptions opt;
        opt.criterion = cfg_.criterion;
        opt.samples = cfg_.samples;
        opt.tol_mm = cfg_.tol_mm;
        detail::grow_search_work(short_, limits_, opt, work_);
    }
}

FollowLead::FollowLead(const FollowConfig& cfg, const LongModel& model)
    : cfg_(cfg), kind_(FollowSolver::LongClosest), long_(model) {
    init();
}

FollowLead::FollowLead(const FollowConfig& cfg) : cfg_(cfg), kind_(FollowSolver::None) {
    init();
}

void FollowLead::init() {
    lead_base_ = n() - cfg_.lead_modules * cfg_.links_per_module;
    shifted_.assign(cfg_.snake.n(), 0.0);
}

void FollowLead::lead_frame(double s, const double* q, double* T) const noexcept {
    fk_frame(cfg_.snake, q, static_cast<std::size_t>(lead_base_), s, T);
}

// snakeik.motion.follow.lead.first_crossing with the lead's gap in frame T (gap_in_frame).
FollowCrossing FollowLead::crossing(const double* T, double u) const noexcept {
    const auto gap = [&](const double* p) noexcept {
        double x[3];
        detail::point_in_frame(T, p, x);
        if (cfg_.gap == FollowGap::Chord) return std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) - cfg_.gap_radius;
        const double rho = std::sqrt(x[0] * x[0] + x[1] * x[1]) - cfg_.gap_a1;
        return std::sqrt(rho * rho + x[2] * x[2]) - cfg_.gap_a2;
    };
    const double* P = cfg_.path.data();
    const double* cum = cfg_.cum.data();
    const std::size_t k = cfg_.cum.size();
    // the point at arc length u (snakeik.motion.curves.point_at: clamped to the ends), then the path's points
    // after it (searchsorted(cum, u, "right"))
    const double uc = std::min(std::max(u, 0.0), cum[k - 1]);
    const std::size_t i0 = static_cast<std::size_t>(std::upper_bound(cum, cum + k, u) - cum);
    double a[3], ua = u;
    if (uc >= cum[k - 1]) {
        for (int r = 0; r < 3; ++r) a[r] = P[3 * (k - 1) + r];
    } else {
        const std::size_t j = static_cast<std::size_t>(std::upper_bound(cum, cum + k, uc) - cum) - 1;
        const double t = (uc - cum[j]) / (cum[j + 1] - cum[j]);
        for (int r = 0; r < 3; ++r) a[r] = P[3 * j + r] + t * (P[3 * (j + 1) + r] - P[3 * j + r]);
    }
    FollowCrossing out;
    double ga = gap(a);
    for (std::size_t i = i0; i < k; ++i) {
        const double* b = P + 3 * i;
        const double gb = gap(b);
        if (ga < 0.0 && gb >= 0.0) {  // the gap is continuous along the segment
            double lo = 0.0, hi = 1.0;
            for (int it = 0; it < kBisections; ++it) {
                const double mid = 0.5 * (lo + hi);
                if (mid <= lo || mid >= hi) break;  // no double between them: the later steps change nothing
                double m[3];
                for (int r = 0; r < 3; ++r) m[r] = a[r] + mid * (b[r] - a[r]);
                if (gap(m) < 0.0) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            for (int r = 0; r < 3; ++r) out.point[r] = a[r] + hi * (b[r] - a[r]);
            out.arc_mm = ua + hi * (cum[i] - ua);
            out.found = true;
            return out;
        }
        for (int r = 0; r < 3; ++r) a[r] = b[r];
        ga = gb;
        ua = cum[i];
    }
    return out;
}

void FollowLead::solve_lead(const double* T, const double* point, const double* reference, double* q_lead,
                            FollowAnswer& out) noexcept {
    double p[3];
    detail::point_in_frame(T, point, p);
    SearchOptions opt;
    opt.criterion = cfg_.criterion;
    opt.samples = cfg_.samples;
    opt.tol_mm = cfg_.tol_mm;
    detail::closest_ik(static_cast<detail::ClosestKind>(kind_), short_, limits_, long_, work_, opt, cfg_.long_steps,
                       lead_links(), p, reference, q_lead, out.error_mm, out.status);
}

FollowAnswer FollowLead::solve_at(double s, double* q, double u, const double* reference) noexcept {
    double T[16];
    lead_frame(s, q, T);
    FollowAnswer out;
    out.via = crossing(T, u);
    if (!out.via.found || kind_ == FollowSolver::None) return out;
    double ref[kMaxLongLinks];
    const int nl = lead_links();
    const double* from = reference != nullptr ? reference : q + lead_base_;
    std::copy(from, from + nl, ref);
    solve_lead(T, out.via.point, ref, q + lead_base_, out);
    return out;
}

FollowAnswer FollowLead::step(double& s, double* q, double u) noexcept {
    const int N = n(), c = cfg_.lead_modules * cfg_.links_per_module;
    double* shifted = shifted_.data();
    for (int i = 0; i < N; ++i) shifted[i] = i < N - c ? q[i + c] : q[i];  // shift_modules; the lead keeps its own
    const double s_new = s + advance_mm();
    const FollowAnswer out = solve_at(s_new, shifted, u, nullptr);
    if (out.via.found) {
        s = s_new;
        std::copy(shifted, shifted + N, q);
    }
    return out;
}

}  // namespace snakeik
