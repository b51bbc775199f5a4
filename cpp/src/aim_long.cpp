// Aiming lead modules of 2n >= 6 links by Gauss-Newton from seeds (aim_long.hpp, docs/aiming.md).
#include "snakeik/aim_long.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "aim_common.hpp"
#include "dense_solve.hpp"
#include "snakeik/batch.hpp"
#include "snakeik/kinematics.hpp"

namespace snakeik {
namespace {

using aim::detail::angle_between;
using aim::detail::clampd;
using aim::detail::kInf;
using aim::detail::kPi;
constexpr double kConverge = 0.01;            // a seed has converged at this fraction of both tolerances
constexpr int kMaxUnknowns = kAimLongMaxLinks + 1;


struct Pose {
    double q[kAimLongMaxLinks];
    double s;
};

struct Eval {
    double tip[3], axis[3];
    double res[6];
    double cost;
    double frames[(kAimLongMaxLinks + 1) * 16];
};

void evaluate(const AimLongModel& m, const Pose& p, const double* target, const double* u, Eval& e) noexcept {
    fk_frames(m.chain, p.q, e.frames);
    const double* t = e.frames + m.n * 16;
    e.tip[0] = t[3] + p.s;
    e.tip[1] = t[7];
    e.tip[2] = t[11];
    e.axis[0] = t[0];
    e.axis[1] = t[4];
    e.axis[2] = t[8];
    e.cost = 0;
    for (int k = 0; k < 3; ++k) {
        e.res[k] = e.tip[k] - target[k];
        e.res[3 + k] = m.tool * (e.axis[k] - u[k]);
    }
    for (double r : e.res) e.cost += r * r;
}


inline double tip_error(const Eval& e) noexcept {
    return std::sqrt(e.res[0] * e.res[0] + e.res[1] * e.res[1] + e.res[2] * e.res[2]);
}

void clamp_pose(const AimLongModel& m, Pose& p) noexcept {
    for (int i = 0; i < m.n; ++i) p.q[i] = clampd(p.q[i], m.chain.lower[i], m.chain.upper[i]);
    p.s = m.stage ? clampd(p.s, m.ins_lo, m.ins_hi) : m.s0;
}

// Minimum-norm damped Gauss-Newton, dx = J^T (J J^T + lambda I)^-1 (-r), projected onto the limits; stops when
// both errors are within kConverge of the tolerances, or when no step lowers the cost.  Returns converged.
bool descend(const AimLongModel& m, Pose& p, const double* target, const double* u, const AimOptions& opt,
             Eval& e) noexcept {
    clamp_pose(m, p);
    evaluate(m, p, target, u, e);
    const int nv = m.n + (m.stage ? 1 : 0);
    double mu = 1e-3;
    for (int it = 0; it < kAimLongSteps; ++it) {
        if (tip_error(e) <= kConverge * opt.tol_mm && angle_between(e.axis, u) <= kConverge * opt.tol_rad) return true;
        double J[6][kMaxUnknowns];
        for (int i = 0; i < m.n; ++i) {
            const double* f = e.frames + i * 16;
            const double z[3] = {f[2], f[6], f[10]};
            const double d[3] = {e.tip[0] - (f[3] + p.s), e.tip[1] - f[7], e.tip[2] - f[11]};
            J[0][i] = z[1] * d[2] - z[2] * d[1];
            J[1][i] = z[2] * d[0] - z[0] * d[2];
            J[2][i] = z[0] * d[1] - z[1] * d[0];
            J[3][i] = m.tool * (z[1] * e.axis[2] - z[2] * e.axis[1]);
            J[4][i] = m.tool * (z[2] * e.axis[0] - z[0] * e.axis[2]);
            J[5][i] = m.tool * (z[0] * e.axis[1] - z[1] * e.axis[0]);
        }
        if (m.stage) {
            J[0][m.n] = 1;
            for (int k = 1; k < 6; ++k) J[k][m.n] = 0;
        }
        double JJ[36];
        double tr = 0;
        for (int r = 0; r < 6; ++r)
            for (int c = 0; c < 6; ++c) {
                double v = 0;
                for (int k = 0; k < nv; ++k) v += J[r][k] * J[c][k];
                JJ[r * 6 + c] = v;
                if (r == c) tr += v;
            }
        bool improved = false;
        for (int tries = 0; tries < 10 && !improved; ++tries) {
            double A[36], y[6];
            for (int k = 0; k < 36; ++k) A[k] = JJ[k];
            for (int r = 0; r < 6; ++r) {
                A[r * 6 + r] += mu * tr / 6.0 + 1e-300;
                y[r] = -e.res[r];
            }
            if (!detail::solve_dense(A, y, 6)) {
                mu *= 10;
                continue;
            }
            Pose n = p;
            for (int k = 0; k < nv; ++k) {
                double dx = 0;
                for (int r = 0; r < 6; ++r) dx += J[r][k] * y[r];
                if (k < m.n) {
                    n.q[k] += dx;
                } else {
                    n.s += dx;
                }
            }
            clamp_pose(m, n);
            Eval en;
            evaluate(m, n, target, u, en);
            if (en.cost < e.cost) {
                p = n;
                e = en;
                mu = std::max(mu * 0.1, 1e-15);
                improved = true;
            } else {
                mu *= 10;
            }
        }
        if (!improved) break;
    }
    return tip_error(e) <= kConverge * opt.tol_mm && angle_between(e.axis, u) <= kConverge * opt.tol_rad;
}

double min_clearance(const AimLongModel& m, const Pose& p, const AimOptions& opt) noexcept {
    if (!aim::detail::has_obstacles(opt)) return kInf;
    double pts[(kAimLongMaxLinks + 1) * 3];
    fk_points(m.chain, p.q, pts);
    for (int i = 0; i <= m.n; ++i) pts[3 * i] += p.s;
    return aim::detail::capsule_clearance(pts, m.n, opt);
}

double cost_of(const AimLongModel& m, const Pose& p, const double* ref, const AimOptions& opt) noexcept {
    const Criterion c = opt.criterion;
    const double d = aim::detail::pose_distance_sq(p.q, ref, m.n, p.s, ref[m.n], m.scale);
    const double lim =
        c == Criterion::Limits ? aim::detail::limits_cost(m.chain.lower.data(), m.chain.upper.data(), m.n, p.q) : 0.0;
    const double clr = c == Criterion::Clearance ? min_clearance(m, p, opt) : 0.0;
    return aim::detail::criterion_cost(c, d, lim, clr);
}

// Seed k >= 1: a Weyl sequence over the joint ranges (finite parts of [-pi, pi] where a range is wider), the
// stage over target x +- the reach; the same sequence for every target (batch == rows).
void seed(const AimLongModel& m, int k, const double* target, Pose& p) noexcept {
    static constexpr double kAlpha[kAimLongMaxLinks + 1] = {
        0.41421356237309515, 0.7320508075688772, 0.2360679774997898, 0.6457513110645907, 0.3166247903554,
        0.6055512754639891,  0.1231056256176606, 0.3588989435406735, 0.7958315233127191, 0.3851648071345037,
        0.5677643628300219,  0.0827625303112684, 0.1622776601683795, 0.4031242374328485, 0.7445626465380286,
        0.8309518948453007,  0.1904157598234297};
    for (int i = 0; i < m.n; ++i) {
        const double lo = std::max(m.chain.lower[i], -kPi), hi = std::min(m.chain.upper[i], kPi);
        const double t = k * kAlpha[i] - std::floor(k * kAlpha[i]);
        p.q[i] = lo + (hi - lo) * t;
    }
    const double t = k * kAlpha[m.n] - std::floor(k * kAlpha[m.n]);
    p.s = m.stage ? clampd(target[0] - m.scale + 2.0 * m.scale * t, m.ins_lo, m.ins_hi) : m.s0;
}


}  // namespace

bool make_aim_long_model(const Chain& chain, bool stage, double ins_lo, double ins_hi, double s0,
                         AimLongModel& out) noexcept {
    const std::size_t n = chain.n();
    if (n == 0 || n > static_cast<std::size_t>(kAimLongMaxLinks) || !(ins_lo <= ins_hi)) return false;
    if (!(chain.a[n - 1] > 0)) return false;
    out.chain = chain;
    out.chain.base = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    out.n = static_cast<int>(n);
    out.stage = stage;
    out.ins_lo = ins_lo;
    out.ins_hi = ins_hi;
    out.s0 = s0;
    out.scale = 0;
    for (double a : chain.a) out.scale += std::fabs(a);
    out.tool = chain.a[n - 1];
    out.has_position = make_long_model(chain, out.position) && out.position.full_turn;
    return true;
}

AimLongAnswer aim_long(const AimLongModel& m, const double* target, const double* direction, const double* reference,
                       const AimOptions& opt) noexcept {
    AimLongAnswer ans;
    const double* u = direction;
    Pose best{}, best_res{};
    double best_cost = kInf, best_res_cost = kInf;
    int converged = 0;
    const int wanted = opt.criterion == Criterion::Closest ? 1 : kAimLongCandidates;
    int seeds = opt.nearest ? kAimLongSeeds : kAimLongQuickSeeds;
    if (m.has_position) {
        // a tip outside the workspace (the exact position solver's verdict, at the fixed stage or, with the stage
        // free, at the stage value nearest the target's x) cannot be aimed: a few seeds find the best compromise;
        // the full budget is for targets whose position is reachable
        const double sv = m.stage ? clampd(target[0], m.ins_lo, m.ins_hi) : m.s0;
        const double t[3] = {target[0] - sv, target[1], target[2]};
        double q[kAimLongMaxLinks];
        ClosestOptions po;
        po.tol_mm = opt.tol_mm;
        if (solve_long_closest(m.position, t, reference, po, q).status != Status::Reached) seeds = kAimLongFarSeeds;
    }
    for (int k = 0; k < seeds && converged < wanted; ++k) {
        Pose p;
        if (k == 0) {
            for (int i = 0; i < m.n; ++i) p.q[i] = reference[i];
            p.s = reference[m.n];
        } else {
            seed(m, k, target, p);
            if (m.has_position && (k & 1)) {
                // a seed on the target: the exact position solve closest to the Weyl seed, at its stage value
                const double t[3] = {target[0] - p.s, target[1], target[2]};
                double q[kAimLongMaxLinks];
                ClosestOptions po;
                po.tol_mm = opt.tol_mm;
                if (solve_long_closest(m.position, t, p.q, po, q).status == Status::Reached)
                    for (int i = 0; i < m.n; ++i) p.q[i] = q[i];
            }
        }
        Eval e;
        const bool ok = descend(m, p, target, u, opt, e);
        if (e.cost < best_res_cost) {
            best_res_cost = e.cost;
            best_res = p;
        }
        if (!ok || !aim::detail::fit_joints(m.chain.lower.data(), m.chain.upper.data(), m.n, p.q)) continue;
        ++converged;
        const double c = cost_of(m, p, reference, opt);
        if (c < best_cost) {
            best_cost = c;
            best = p;
        }
    }
    const Pose& chosen = converged > 0 ? best : best_res;
    for (int i = 0; i < m.n; ++i) ans.q[i] = chosen.q[i];
    ans.s = chosen.s;
    Eval e;
    evaluate(m, chosen, target, u, e);
    for (int k = 0; k < 3; ++k) {
        ans.tip[k] = e.tip[k];
        ans.axis[k] = e.axis[k];
    }
    ans.error_mm = tip_error(e);
    ans.error_rad = angle_between(e.axis, u);
    ans.clearance_mm = min_clearance(m, chosen, opt);
    ans.solutions = converged;
    ans.status = (ans.error_mm <= opt.tol_mm && ans.error_rad <= opt.tol_rad) ? Status::Reached : Status::Unreachable;
    return ans;
}

void aim_long_batch(const AimLongModel& m, std::size_t count, const AimBatchIO& io, const AimOptions& opt,
                    std::size_t threads) {
    const std::size_t n = static_cast<std::size_t>(m.n);
    parallel_for(count, threads, [&](std::size_t i) {
        const double* ref = io.reference + (io.ref_rows == 1 ? 0 : i * (n + 1));
        aim::detail::write_row(io, i, n, aim_long(m, io.targets + 3 * i, io.directions + 3 * i, ref, opt));
    });
}

}  // namespace snakeik
