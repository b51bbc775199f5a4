// TOPP-RA for per-joint velocity and acceleration limits (snakeik/topp.hpp).
#include "snakeik/topp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace snakeik {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kTiny = 1e-8;     // toppra.constants.TINY: the forward pass's margin, (rad/s)^2 in x
constexpr double kSmall = 1e-5;    // toppra.constants.SMALL: slack of the start velocity's check
constexpr double kMaxX = 1e16;     // toppra.constants.JVEL_MAXSD^2: x where no joint moves
constexpr int kMaxTries = 10;      // toppra.constants.MAX_TRIES: forward steps retried from a lowered x
constexpr double kParallel = 1e-12;  // relative slack of a pair of parallel bounds on u

using Lin = ToppConstraint;

// The 4 d acceleration constraints of stage i (i < N) into c; returns their count.
std::size_t stage_constraints(std::size_t d, const double* dq, const double* ddq, const double* amax, std::size_t i,
                              double delta, Lin* c) noexcept {
    std::size_t k = 0;
    const double* a0 = dq + i * d;
    const double* b0 = ddq + i * d;
    const double* a1 = dq + (i + 1) * d;
    const double* b1 = ddq + (i + 1) * d;
    for (std::size_t j = 0; j < d; ++j) {
        const double a2 = a1[j] + 2.0 * delta * b1[j];
        c[k++] = {a0[j], b0[j], amax[j]};
        c[k++] = {-a0[j], -b0[j], amax[j]};
        c[k++] = {a2, b1[j], amax[j]};
        c[k++] = {-a2, -b1[j], amax[j]};
    }
    return k;
}

// The interval [lo, hi] of x over which some u satisfies every constraint (Fourier-Motzkin elimination of u);
// false where it is empty.
bool project_x(const Lin* c, std::size_t m, double& lo, double& hi) noexcept {
    lo = -kInf;
    hi = kInf;
    const auto bound = [&](double coef, double rhs, double scale) noexcept {
        if (coef > 0.0) {
            hi = std::min(hi, rhs / coef);
        } else if (coef < 0.0) {
            lo = std::max(lo, rhs / coef);
        } else if (rhs < -kParallel * scale) {
            return false;
        }
        return true;
    };
    for (std::size_t k = 0; k < m; ++k)
        if (c[k].a == 0.0 && !bound(c[k].b, c[k].g, std::fabs(c[k].g) + 1.0)) return false;
    for (std::size_t k = 0; k < m; ++k) {
        if (!(c[k].a > 0.0)) continue;  // an upper bound on u: u <= (g_k - b_k x) / a_k
        for (std::size_t l = 0; l < m; ++l) {
            if (!(c[l].a < 0.0)) continue;  // a lower bound on u: u >= (g_l - b_l x) / a_l
            // (g_l - b_l x) / a_l <= (g_k - b_k x) / a_k, times a_k (-a_l) > 0
            const double coef = c[l].b * c[k].a - c[k].b * c[l].a;
            const double rhs = c[l].g * c[k].a - c[k].g * c[l].a;
            const double scale = std::fabs(c[l].g * c[k].a) + std::fabs(c[k].g * c[l].a);
            if (!bound(coef, rhs, scale)) return false;
        }
    }
    return lo <= hi;
}

// The largest u at x that satisfies every constraint; false where none does.
bool max_u(const Lin* c, std::size_t m, double x, double& u) noexcept {
    double lo = -kInf, hi = kInf;
    for (std::size_t k = 0; k < m; ++k) {
        const double r = c[k].g - c[k].b * x;
        if (c[k].a > 0.0) {
            hi = std::min(hi, r / c[k].a);
        } else if (c[k].a < 0.0) {
            lo = std::max(lo, r / c[k].a);
        } else if (r < 0.0) {
            return false;
        }
    }
    if (!(lo <= hi) || !std::isfinite(hi)) return false;
    u = hi;
    return true;
}

}  // namespace

ToppStatus topp_ra(std::size_t points, std::size_t d, const double* grid, const double* dq, const double* ddq,
                   const double* vmax, const double* amax, double x_start, double x_end, double* sd,
                   ToppWork& work) noexcept {
    for (std::size_t i = 0; i < points; ++i) sd[i] = kNaN;
    if (points < 2 || d == 0) return ToppStatus::BadInput;
    for (std::size_t j = 0; j < d; ++j)
        if (!(vmax[j] > 0.0) || !(amax[j] > 0.0)) return ToppStatus::BadInput;
    const std::size_t N = points - 1;
    work.klo.assign(points, 0.0);
    work.khi.assign(points, 0.0);
    // the velocity bound of each grid point
    const auto xmax_at = [&](std::size_t i) noexcept {
        double x = kMaxX;
        for (std::size_t j = 0; j < d; ++j) {
            const double a = std::fabs(dq[i * d + j]);
            if (a > 0.0) x = std::min(x, (vmax[j] / a) * (vmax[j] / a));
        }
        return x;
    };
    // backward: the controllable sets
    work.klo[N] = x_end;
    work.khi[N] = x_end;
    if (x_end > xmax_at(N)) return ToppStatus::Uncontrollable;
    work.c.resize(4 * d + 4);
    ToppConstraint* c = work.c.data();
    const std::size_t dd = d;
    for (std::size_t ii = N; ii-- > 0;) {
        const double delta = grid[ii + 1] - grid[ii];
        std::size_t m = stage_constraints(dd, dq, ddq, amax, ii, delta, c);
        c[m++] = {2.0 * delta, 1.0, work.khi[ii + 1]};
        c[m++] = {-2.0 * delta, -1.0, -work.klo[ii + 1]};
        c[m++] = {0.0, 1.0, xmax_at(ii)};
        c[m++] = {0.0, -1.0, 0.0};
        double lo, hi;
        if (!project_x(c, m, lo, hi)) return ToppStatus::Uncontrollable;
        work.klo[ii] = std::max(lo, 0.0);
        work.khi[ii] = hi;
    }
    if (x_start + kSmall < work.klo[0] || work.khi[0] + kSmall < x_start) return ToppStatus::Uncontrollable;
    // forward: the largest controllable path acceleration at every stage
    double x = x_start;
    sd[0] = std::sqrt(std::max(x, 0.0));
    for (std::size_t i = 0; i < N; ++i) {
        const double delta = grid[i + 1] - grid[i];
        std::size_t m = stage_constraints(dd, dq, ddq, amax, i, delta, c);
        c[m++] = {2.0 * delta, 1.0, work.khi[i + 1]};
        c[m++] = {-2.0 * delta, -1.0, -work.klo[i + 1]};
        double u = 0.0;
        int tries = 0;
        while (!max_u(c, m, x, u)) {
            if (++tries > kMaxTries) {
                for (std::size_t k = i + 1; k < points; ++k) sd[k] = kNaN;
                return ToppStatus::Uncontrollable;
            }
            x = std::max(x - kTiny, 0.999 * x);
            sd[i] = std::sqrt(std::max(x, 0.0));
        }
        double next = x + 2.0 * delta * u;
        next = std::max(next - kTiny, 0.9999 * next);
        x = std::min(work.khi[i + 1], std::max(work.klo[i + 1], next));
        sd[i + 1] = std::sqrt(std::max(x, 0.0));
    }
    return ToppStatus::Ok;
}

}  // namespace snakeik
