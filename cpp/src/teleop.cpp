// The teleoperation tick (snakeik/teleop.hpp): Python's snakeik.motion.Teleop.step written once in C++, with the
// same operations in the same order (the limiter is a few float operations per joint).
#include "snakeik/teleop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "branch_inline.hpp"
#include "closest_ik.hpp"

namespace snakeik {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kLanded = 1e-12;  // |q - goal| (rad) above which the command has not landed on the goal

// snakeik.motion.teleop.limit_speed: the largest speed from which braking by adt per tick stops within `room`,
// by the exact discrete stopping distance: from v = adt (m + f) the clamp travels dt adt (m + 1) (m / 2 + f).
inline double limit_speed(double room, double adt, double dt) noexcept {
    const double R = std::max(room, 0.0) / (adt * dt);
    double m = std::floor((std::sqrt(8.0 * R + 1.0) - 1.0) * 0.5);
    if (m * (m + 1) * 0.5 > R) {
        m -= 1;
    } else if ((m + 1) * (m + 2) * 0.5 <= R) {
        m += 1;
    }
    return adt * (m * 0.5 + R / (m + 1));
}


}  // namespace

Teleop::Teleop(const TeleopConfig& cfg, const ShortModel& model, const ShortLimits& limits, TeleopSolver kind,
               const double* q0)
    : cfg_(cfg), kind_(kind), short_(model), limits_(limits) {
    dt_ = 1.0 / cfg_.rate_hz;
    for (int i = 0; i < cfg_.n; ++i) adt_[i] = cfg_.amax[i] * dt_;
    if (kind_ == TeleopSolver::ShortSearch) {  // so that no step allocates
        SearchOptions opt;
        opt.tol_mm = cfg_.tol_mm;
        opt.tracking = true;
        detail::grow_search_work(short_, limits_, opt, work_);
    }
    reset(q0);
}

Teleop::Teleop(const TeleopConfig& cfg, const LongModel& model, const double* q0)
    : cfg_(cfg), kind_(TeleopSolver::LongClosest), long_(model) {
    dt_ = 1.0 / cfg_.rate_hz;
    for (int i = 0; i < cfg_.n; ++i) adt_[i] = cfg_.amax[i] * dt_;
    reset(q0);
}

void Teleop::reset(const double* q0) noexcept {
    for (int i = 0; i < cfg_.n; ++i) {
        q_[i] = q0 != nullptr ? q0[i] : 0.0;
        v_[i] = 0.0;
        goal_[i] = q_[i];
    }
    status_ = TeleopStatus::Tracking;
    reachable_ = true;
    error_mm_ = 0.0;
    ticks_ = 0;
}

void Teleop::solve(const double* target_world, double* goal, double& err) noexcept {
    // the target in the base frame: R^T (p - o), as snakeik.ik.frames.points_to_base computes it
    double p[3] = {target_world[0], target_world[1], target_world[2]};
    if (!cfg_.base_identity) detail::point_in_frame(cfg_.base_pose, target_world, p);
    const double* ref = cfg_.reference_goal ? goal_ : q_;
    SearchOptions opt;
    opt.tol_mm = cfg_.tol_mm;
    Status status;
    detail::closest_ik(static_cast<detail::ClosestKind>(kind_), short_, limits_, long_, work_, opt, cfg_.long_steps,
                       cfg_.n, p, ref, goal, err, status, /*bounded=*/true);
}

double Teleop::stop_motion(const double* v) const noexcept {
    double d = 0.0;
    for (int i = 0; i < cfg_.n; ++i) d += (v[i] * v[i] / (2.0 * cfg_.amax[i]) + std::fabs(v[i]) * dt_) * cfg_.reach[i];
    return d;
}

double Teleop::clearance_mm(const double* q) const noexcept {
    if (!guarded()) return kInf;
    double pts[3 * (kTeleopMaxJoints + 1)];  // the joint points, for the meshes' fields
    pts[0] = cfg_.base_pt[0], pts[1] = cfg_.base_pt[1], pts[2] = cfg_.base_pt[2];
    // the chain's joint points in the world frame (Teleop._chain_points), then every link against every sphere
    const double* R = cfg_.base_rot;
    double r00 = R[0], r01 = R[1], r02 = R[2], r10 = R[3], r11 = R[4], r12 = R[5], r20 = R[6], r21 = R[7],
           r22 = R[8];
    double px = cfg_.base_pt[0], py = cfg_.base_pt[1], pz = cfg_.base_pt[2];
    double best = kInf;
    const std::size_t m = cfg_.radii.size();
    for (int i = 0; i < cfg_.n; ++i) {
        const double c = std::cos(q[i] + cfg_.off[i]), s = std::sin(q[i] + cfg_.off[i]);
        const double a = cfg_.a[i], d = cfg_.d[i], ca = cfg_.ca[i], sa = cfg_.sa[i];
        const double nx0 = c * r00 + s * r01, nx1 = c * r10 + s * r11, nx2 = c * r20 + s * r21;
        const double ny0 = -s * r00 + c * r01, ny1 = -s * r10 + c * r11, ny2 = -s * r20 + c * r21;
        const double qx = px + a * nx0 + d * r02, qy = py + a * nx1 + d * r12, qz = pz + a * nx2 + d * r22;
        // the link from (px, py, pz) to (qx, qy, qz)
        const double ux = qx - px, uy = qy - py, uz = qz - pz;
        const double L2 = ux * ux + uy * uy + uz * uz;
        for (std::size_t j = 0; j < m; ++j) {
            const double wx = cfg_.centers[3 * j] - px, wy = cfg_.centers[3 * j + 1] - py,
                         wz = cfg_.centers[3 * j + 2] - pz;
            double t = L2 > 0.0 ? (wx * ux + wy * uy + wz * uz) / L2 : 0.0;
            t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
            const double dx = wx - t * ux, dy = wy - t * uy, dz = wz - t * uz;
            const double dist = std::sqrt(dx * dx + dy * dy + dz * dz) - cfg_.radii[j];
            if (dist < best) best = dist;
        }
        px = qx;
        py = qy;
        pz = qz;
        pts[3 * (i + 1)] = qx, pts[3 * (i + 1) + 1] = qy, pts[3 * (i + 1) + 2] = qz;
        r00 = nx0;
        r10 = nx1;
        r20 = nx2;
        const double n01 = ca * ny0 + sa * r02, n11 = ca * ny1 + sa * r12, n21 = ca * ny2 + sa * r22;
        const double n02 = -sa * ny0 + ca * r02, n12 = -sa * ny1 + ca * r12, n22 = -sa * ny2 + ca * r22;
        r01 = n01;
        r11 = n11;
        r21 = n21;
        r02 = n02;
        r12 = n12;
        r22 = n22;
    }
    if (!cfg_.fields.empty())
        best = std::min(best, field_min_clearance(cfg_.fields.data(), cfg_.fields.size(), pts,
                                                  static_cast<std::size_t>(cfg_.n + 1), cfg_.link_radius));
    return best;
}

TeleopStatus Teleop::step(const double* target) noexcept {
    const int n = cfg_.n;
    double goal[kTeleopMaxJoints], err = 0.0;
    solve(target, goal, err);
    const bool reachable = err <= cfg_.tol_mm;
    const double dt = dt_;
    double nq[kTeleopMaxJoints], nv[kTeleopMaxJoints];
    bool limited = false;
    for (int i = 0; i < n; ++i) {
        const double qi = q_[i], vi = v_[i], gi = goal[i];
        const double vm = cfg_.vmax[i], adt = adt_[i];
        const double e = gi - qi;
        const double ae = std::fabs(e);
        // largest speed from which the joint still stops at the goal (discrete-time braking) ...
        double vs = ae > 0.0 ? adt * (std::sqrt(0.25 + 2.0 * ae / (adt * dt)) - 0.5) : 0.0;
        // ... plus the goal's own speed where it moves away along e (velocity feed-forward)
        double vff = (gi - goal_[i]) / dt;
        vff = e >= 0.0 ? vff : -vff;
        if (vff > 0.0) vs = vs + std::min(vff, vm);
        double vd = std::min(std::min(vm, vs), ae / dt);
        vd = e >= 0.0 ? vd : -vd;
        // ... and before the joint limit in the direction of motion
        const double room = vd > 0.0 ? (cfg_.upper[i] - qi) : (qi - cfg_.lower[i]);
        const double vl = limit_speed(room, adt, dt);
        if (std::fabs(vd) > vl) vd = vd > 0.0 ? vl : -vl;
        double vn = std::min(std::max(vd, vi - adt), vi + adt);
        vn = std::min(std::max(vn, -vm), vm);
        if (vn != vd) limited = true;
        double qn = qi + vn * dt;
        if (vn == vd && ae <= vm * dt && std::fabs(vd) * dt >= ae) qn = gi;  // lands on the goal this tick
        qn = std::min(std::max(qn, cfg_.lower[i]), cfg_.upper[i]);  // (an ulp past a limit after braking to it)
        nq[i] = qn;
        nv[i] = (qn - qi) / dt;
        if (std::fabs(qn - gi) > kLanded) limited = true;
    }
    bool blocked = false;
    if (guarded() && !(clearance_mm(nq) > cfg_.required_mm + stop_motion(nv))) {
        // one step of maximal braking from the previous command (its braking path is certified)
        blocked = true;
        for (int i = 0; i < n; ++i) {
            const double vi = v_[i], adt = adt_[i];
            const double vn = vi > adt ? vi - adt : (vi < -adt ? vi + adt : 0.0);
            nq[i] = q_[i] + vn * dt;
            nv[i] = vn;
        }
    }
    for (int i = 0; i < n; ++i) {
        q_[i] = nq[i];
        v_[i] = nv[i];
        goal_[i] = goal[i];
    }
    reachable_ = reachable;
    error_mm_ = reachable ? 0.0 : err;
    if (blocked) {
        status_ = TeleopStatus::Blocked;
    } else if (!reachable) {
        status_ = TeleopStatus::Unreachable;
    } else {
        status_ = limited ? TeleopStatus::Moving : TeleopStatus::Tracking;
    }
    ++ticks_;
    return status_;
}

}  // namespace snakeik
