// The hot kernels of the branch geometry (exact_branch.hpp), inline for the core's own sources: the public
// functions of exact_branch.cpp call these, and exact_short.cpp / exact_long.cpp inline them.  The operation
// order is exactly that of the public functions (the core is built with -ffp-contract=off), so an inlined call
// returns the same bits as the out-of-line one.  Private: not installed, not for users' builds (whose flags
// may contract a * b + c into a fused multiply-add).
#pragma once

#include <cmath>
#include <limits>

#include "snakeik/exact_branch.hpp"

namespace snakeik {
namespace exact {
namespace detail {

inline constexpr double kInvTwoPi = 1.0 / kTwoPi;

// numpy's maximum: NaN when either is NaN.
inline double nmax(double a, double b) noexcept {
    if (a != a) return a;
    if (b != b) return b;
    return a > b ? a : b;
}
// numpy's clip into [-1, 1] (NaN stays NaN).
inline double clip1(double v) noexcept { return v < -1.0 ? -1.0 : (v > 1.0 ? 1.0 : v); }
// A safe divisor: zeros replaced by 1 (the result is masked where it was zero).
inline double nonzero(double v) noexcept { return v != 0.0 ? v : 1.0; }
inline double sign(double v) noexcept { return v < 0.0 ? -1.0 : 1.0; }

// d - 2 pi nearbyint(d / (2 pi)) as it is squared: where |v| < 0.5 (v = d times 1 / (2 pi), or d / (2 pi)),
// nearbyint(v) is +-0 and d - (+-0) 2 pi = d up to the sign of a zero, so the libm call is skipped.
inline double wrapped_for_square(double d, double v) noexcept {
    return std::fabs(v) < 0.5 ? d : d - std::nearbyint(v) * kTwoPi;
}

// std::fmin / std::fmax as glibc computes them on x86-64 (minsd / maxsd on ordered operands: a < b ? a : b,
// so the zeros come out as there; a NaN operand gives the other one), inline.
inline double fmin(double a, double b) noexcept {
    if (b != b) return a;
    if (a != a) return b;
    return a < b ? a : b;
}
inline double fmax(double a, double b) noexcept {
    if (b != b) return a;
    if (a != a) return b;
    return a > b ? a : b;
}

inline double wrap_angle(double a) noexcept { return a - kTwoPi * std::floor((a + kPi) * kInvTwoPi); }

inline void to_joint(const ShortModel& m, const double* theta, double* q) noexcept {
    for (int i = 0; i < m.n; ++i) q[i] = wrap_angle(theta[i] - m.offset[i]);
}

inline Quadratic quadratic_roots(double a, double b, double c) noexcept {
    Quadratic out;
    out.disc = b * b - 4.0 * a * c;
    const double s = -0.5 * (b + std::copysign(std::sqrt(nmax(out.disc, 0.0)), b));
    out.r1 = s / a;
    out.r2 = (s != 0.0 && out.disc > 0.0) ? c / s : out.r1;
    return out;
}

// frame1 from c1 = cos(t1), s1 = sin(t1).
inline Vec3 frame1_cs(const ShortModel& m, double c1, double s1, double x, double y, double z) noexcept {
    const double e1 = m.eps[0];
    return {x * c1 + y * s1 - m.a[0], e1 * z, -e1 * (y * c1 - x * s1)};
}

inline Vec3 frame1(const ShortModel& m, double t1, double x, double y, double z) noexcept {
    return frame1_cs(m, std::cos(t1), std::sin(t1), x, y, z);
}

inline URoots u_roots(const ShortModel& m, double K, double h) noexcept {
    const double a2 = m.a[1], L = m.L;
    const double B = 4.0 * m.a[2] * K;
    const double C0 = -(K * K + 4.0 * a2 * a2 * h * h);
    const Quadratic q = quadratic_roots(L, B, C0);
    URoots out{q.r1, q.r2, 0.0};
    // f(u_re) = -disc / (4 L) = 4 a2^2 (u^2 - |(u c3, u s3)|^2)
    if (q.disc < 0.0) out.miss = -q.disc / (32.0 * std::fabs(L) * a2 * a2 * nmax(std::fabs(q.r1), 1e-300));
    return out;
}

// roots() without at_q (left 0): what the violations need; from c1 = cos(t1), s1 = sin(t1).
inline Roots roots_only_cs(const ShortModel& m, double x, double y, double z, double c1, double s1) noexcept {
    const double a2 = m.a[1], a3 = m.a[2], a4 = m.a[3];
    const Vec3 q = frame1_cs(m, c1, s1, x, y, z);
    Roots out;
    out.qx = q.x;
    out.qy = q.y;
    out.qz = q.z;
    out.K = q.x * q.x + q.y * q.y + q.z * q.z - a2 * a2 - a4 * a4 + a3 * a3;
    const URoots u = u_roots(m, out.K, q.z);
    out.u1 = u.u1;
    out.u2 = u.u2;
    out.miss = u.miss;
    return out;
}

inline Roots roots_only(const ShortModel& m, double x, double y, double z, double t1) noexcept {
    return roots_only_cs(m, x, y, z, std::cos(t1), std::sin(t1));
}

inline Roots roots(const ShortModel& m, double x, double y, double z, double t1) noexcept {
    Roots out = roots_only(m, x, y, z, t1);
    out.at_q = std::atan2(out.qy, out.qx);
    return out;
}

inline double violation(const ShortModel& m, double u, double miss) noexcept {
    return nmax(nmax(m.umin - u, u - m.umax), 0.0) + miss;
}

inline RootTerms root_terms(const ShortModel& m, double K, double u) noexcept {
    const double a2 = m.a[1], a3 = m.a[2];
    RootTerms out;
    out.c4 = clip1((u - a3) / m.a[3]);
    out.uc3 = (K - 2.0 * a3 * u) / (2.0 * a2);
    out.s4 = std::sqrt(1.0 - out.c4 * out.c4);
    out.wx = a2 + out.uc3;
    return out;
}

inline double theta3(const ShortModel& m, double qz, double u, double uc3, const double* t3_ref) noexcept {
    if (t3_ref != nullptr && std::fabs(u) <= kUFreeMm) return *t3_ref;
    const double su = sign(u);
    return std::atan2(su * m.eps[1] * qz, su * uc3);
}

// The atan2 term of theta2 (eq. 5): theta2 = at_q - theta2_term(s4).  The term of -s4 is minus the term of
// s4 bit for bit: ((-e2 e3) a4) (-s4) = -(((-e2 e3) a4) s4) exactly, and atan2 is odd in y (glibc computes
// it on |y| and copies the sign of y; C11 F.10.1.4 for the zeros).
inline double theta2_term(const ShortModel& m, double s4, double wx) noexcept {
    return std::atan2(-m.eps[1] * m.eps[2] * m.a[3] * s4, wx);
}

inline double theta2(const ShortModel& m, double at_q, double s4, double wx) noexcept {
    return at_q - theta2_term(m, s4, wx);
}

// The four branches at one theta1 with what their Gauss-Newton steps need (roots, root terms).  Branch
// j = 2 * root + (sin theta4 < 0); the two signs of sin(theta4) of one root share their atan2 calls (atan2
// is odd in y: theta4(-s4) = -theta4(s4), and theta2's term likewise).
// (No initializers of its own: eval4_roots and eval4_angles write what they say.)
struct Eval4 {
    double c1, s1;  // cos(t1), sin(t1)
    Roots r;
    RootTerms rt[2];
    double u[2];
    double viol[2];       // per root, mm
    double t2[4], t4[4];  // per branch, DH
    double t3[2];         // per root, DH (t3_ref where theta3 is free)
};

// First the roots and the violations (no atan2), then the angles: eval4 = eval4_roots + eval4_angles.
inline void eval4_roots(const ShortModel& m, double t1, double x, double y, double z, Eval4& e) noexcept {
    e.c1 = std::cos(t1);
    e.s1 = std::sin(t1);
    e.r = roots_only_cs(m, x, y, z, e.c1, e.s1);
    for (int k = 0; k < 2; ++k) {
        e.u[k] = k == 0 ? e.r.u1 : e.r.u2;
        e.viol[k] = violation(m, e.u[k], e.r.miss);
    }
}

inline void eval4_angles(const ShortModel& m, const double* t3_ref, Eval4& e) noexcept {
    e.r.at_q = std::atan2(e.r.qy, e.r.qx);
    for (int k = 0; k < 2; ++k) {
        const double u = e.u[k];
        const RootTerms t = root_terms(m, e.r.K, u);
        e.rt[k] = t;
        e.t3[k] = theta3(m, e.r.qz, u, t.uc3, t3_ref);
        const double A = theta2_term(m, t.s4, t.wx);
        const double B = std::atan2(t.s4, t.c4);
        e.t2[2 * k] = e.r.at_q - A;
        e.t2[2 * k + 1] = e.r.at_q - (-A);
        e.t4[2 * k] = B;
        e.t4[2 * k + 1] = -B;
    }
}

inline void eval4(const ShortModel& m, double t1, double x, double y, double z, const double* t3_ref,
                  Eval4& e) noexcept {
    eval4_roots(m, t1, x, y, z, e);
    eval4_angles(m, t3_ref, e);
}

// The DH angles of branch j of an Eval4 at t1.
inline void eval4_theta(const Eval4& e, double t1, int j, double* th) noexcept {
    th[0] = t1;
    th[1] = e.t2[j];
    th[2] = e.t3[j / 2];
    th[3] = e.t4[j];
}

inline Step gn_step(const ShortModel& m, double qx, double qy, double qz, double K, double u, double c4, double s4,
                    double uc3, double d1, double d2, double d3, double d4) noexcept {
    const double a1 = m.a[0], a2 = m.a[1], a3 = m.a[2], a4 = m.a[3];
    const double e1 = m.eps[0], e2 = m.eps[1], e3 = m.eps[2];
    const double dqx = -e1 * qz;
    const double dqz = e1 * (qx + a1);
    const double dK = 2.0 * e1 * a1 * qz;
    const double fu = 2.0 * m.L * u + 4.0 * a3 * K;
    const double du = -((4.0 * a3 * u - 2.0 * K) * dK - 8.0 * a2 * a2 * qz * dqz) / nonzero(fu);
    const double dt4 = -du / (a4 * nonzero(s4));
    const double duc3 = (dK - 2.0 * a3 * du) / (2.0 * a2);
    const double n3 = uc3 * uc3 + qz * qz;
    const double dt3 = n3 > 0.0 ? (uc3 * e2 * dqz - e2 * qz * duc3) / n3 : 0.0;
    const double nq = qx * qx + qy * qy;
    const double dA = nq > 0.0 ? -qy * dqx / nq : 0.0;
    const double wx = a2 + uc3;
    const double wy = -e2 * e3 * a4 * s4;
    const double nw = wx * wx + wy * wy;
    const double dB = nw > 0.0 ? (wx * (-e2 * e3 * a4 * c4 * dt4) - wy * duc3) / nw : 0.0;
    const double dt2 = dA - dB;
    const double H = 1.0 + dt2 * dt2 + dt3 * dt3 + dt4 * dt4;
    const double step = -(d1 + d2 * dt2 + d3 * dt3 + d4 * dt4) / H;
    if (fu == 0.0 || s4 == 0.0 || !std::isfinite(step)) return {0.0, std::numeric_limits<double>::infinity()};
    return {step, H};
}

// branch_gn_step from the DH angles `theta` of branch j (theta3 as atan2 gives it, not t3_ref) and its terms.
inline Step gn_step_of(const ShortModel& m, const Roots& r, double u, const RootTerms& t, double s4,
                       const double* theta, const double* shift) noexcept {
    double d[4];
    for (int i = 0; i < 4; ++i) {  // joint angles minus the reference, wrapped as batch.gn_step wraps them
        d[i] = wrap_angle(wrap_angle(theta[i] - m.offset[i]) - (shift[i] - m.offset[i]));
    }
    return gn_step(m, r.qx, r.qy, r.qz, r.K, u, t.c4, s4, t.uc3, d[0], d[1], d[2], d[3]);
}

// branch_gn_step of branch j at t1 from an Eval4 at t1 (made with any t3_ref): no trigonometry, except
// theta3's atan2 where the Eval4 took t3_ref (|u| <= kUFreeMm).
inline Step eval4_gn_step(const ShortModel& m, const Eval4& e, double t1, int j, const double* shift) noexcept {
    const int k = j / 2;
    const RootTerms& t = e.rt[k];
    double th[4];
    eval4_theta(e, t1, j, th);
    if (std::fabs(e.u[k]) <= kUFreeMm) th[2] = theta3(m, e.r.qz, e.u[k], t.uc3, nullptr);
    return gn_step_of(m, e.r, e.u[k], t, j % 2 == 0 ? t.s4 : -t.s4, th, shift);
}

inline Vec3 tip4(const ShortModel& m, double c1, double s1, double c2, double s2, double c3, double s3, double c4,
                 double s4) noexcept {
    const double a1 = m.a[0], a2 = m.a[1], a3 = m.a[2], a4 = m.a[3];
    const double e1 = m.eps[0], e2 = m.eps[1], e3 = m.eps[2];
    const double u = a3 + a4 * c4;
    const double wx = a2 + u * c3;
    const double wy = -e2 * e3 * a4 * s4;
    const double px = a1 + (c2 * wx - s2 * wy);
    const double py = -e1 * (e2 * u * s3);
    const double pz = e1 * (s2 * wx + c2 * wy);
    return {c1 * px - s1 * py, s1 * px + c1 * py, pz};
}

inline Vec3 tip2(const ShortModel& m, double c1, double s1, double c2, double s2) noexcept {
    const double px = m.a[0] + m.a[1] * c2;
    return {c1 * px, s1 * px, m.eps[0] * m.a[1] * s2};
}

inline Vec3 fk_theta(const ShortModel& m, const double* theta) noexcept {
    if (m.n == 2) return tip2(m, std::cos(theta[0]), std::sin(theta[0]), std::cos(theta[1]), std::sin(theta[1]));
    return tip4(m, std::cos(theta[0]), std::sin(theta[0]), std::cos(theta[1]), std::sin(theta[1]),
                std::cos(theta[2]), std::sin(theta[2]), std::cos(theta[3]), std::sin(theta[3]));
}

inline double fk_error(const ShortModel& m, const double* theta, double x, double y, double z) noexcept {
    const Vec3 t = fk_theta(m, theta);
    const double dx = t.x - x, dy = t.y - y, dz = t.z - z;
    return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// feasible_points and nearest4_closed given r = hypot(x, y) and phi = atan2(y, x) (nearest4: used where r > 0),
// which a caller may hold already (exact_branch.cpp); nearest4_at writes cos and sin of its theta1 into cs1 (2)
// where not nullptr.
void feasible_points_at(const ShortModel& m, double x, double y, double z, double r, double phi,
                        FeasiblePoints& out) noexcept;
Nearest4 nearest4_at(const ShortModel& m, double x, double y, double z, double r, double phi, double t1_ref,
                     double* cs1 = nullptr) noexcept;

}  // namespace detail
}  // namespace exact
}  // namespace snakeik
