// The branch geometry of the exact solver (docs/exact_solver.md, eqs. 2-9): see exact_branch.hpp.
//
// Each formula keeps the operation order of Python's snakeik.ik.exact.branch / batch, so that the
// two agree to the last bits of their elementary functions.
#include "snakeik/exact_branch.hpp"

#include <cmath>
#include <limits>

namespace snakeik {
namespace exact {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInvTwoPi = 1.0 / kTwoPi;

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

}  // namespace

double wrap_angle(double a) noexcept { return a - kTwoPi * std::floor((a + kPi) * kInvTwoPi); }

void to_joint(const ShortModel& m, const double* theta, double* q) noexcept {
    for (int i = 0; i < m.n; ++i) q[i] = wrap_angle(theta[i] - m.offset[i]);
}

Quadratic quadratic_roots(double a, double b, double c) noexcept {
    Quadratic out;
    out.disc = b * b - 4.0 * a * c;
    const double s = -0.5 * (b + std::copysign(std::sqrt(nmax(out.disc, 0.0)), b));
    out.r1 = s / a;
    out.r2 = (s != 0.0 && out.disc > 0.0) ? c / s : out.r1;
    return out;
}

RealRoots real_roots(double a, double b, double c) noexcept {
    RealRoots out;
    double scale = nmax(nmax(std::fabs(a), std::fabs(b)), std::fabs(c));
    if (!(scale > 0.0)) scale = 1.0;
    a /= scale;
    b /= scale;
    c /= scale;
    if (std::fabs(a) > 1e-13) {
        const Quadratic q = quadratic_roots(a, b, c);
        if (q.disc >= -1e-12) {  // a double root shows up with a tiny negative discriminant: keep it
            out.r1 = q.r1;
            out.r2 = q.r2;
            out.count = 2;
        }
    } else if (std::fabs(b) > 1e-13) {
        out.r1 = out.r2 = -c / b;
        out.count = 1;
    }
    return out;
}

Vec3 frame1(const ShortModel& m, double t1, double x, double y, double z) noexcept {
    const double c1 = std::cos(t1), s1 = std::sin(t1), e1 = m.eps[0];
    return {x * c1 + y * s1 - m.a[0], e1 * z, -e1 * (y * c1 - x * s1)};
}

URoots u_roots(const ShortModel& m, double K, double h) noexcept {
    const double a2 = m.a[1], L = m.L;
    const double B = 4.0 * m.a[2] * K;
    const double C0 = -(K * K + 4.0 * a2 * a2 * h * h);
    const Quadratic q = quadratic_roots(L, B, C0);
    URoots out{q.r1, q.r2, 0.0};
    // f(u_re) = -disc / (4 L) = 4 a2^2 (u^2 - |(u c3, u s3)|^2)
    if (q.disc < 0.0) out.miss = -q.disc / (32.0 * std::fabs(L) * a2 * a2 * nmax(std::fabs(q.r1), 1e-300));
    return out;
}

Roots roots(const ShortModel& m, double x, double y, double z, double t1) noexcept {
    const double a2 = m.a[1], a3 = m.a[2], a4 = m.a[3];
    const Vec3 q = frame1(m, t1, x, y, z);
    Roots out;
    out.qx = q.x;
    out.qy = q.y;
    out.qz = q.z;
    out.K = q.x * q.x + q.y * q.y + q.z * q.z - a2 * a2 - a4 * a4 + a3 * a3;
    const URoots u = u_roots(m, out.K, q.z);
    out.at_q = std::atan2(q.y, q.x);
    out.u1 = u.u1;
    out.u2 = u.u2;
    out.miss = u.miss;
    return out;
}

double violation(const ShortModel& m, double u, double miss) noexcept {
    return nmax(nmax(m.umin - u, u - m.umax), 0.0) + miss;
}

RootTerms root_terms(const ShortModel& m, double K, double u) noexcept {
    const double a2 = m.a[1], a3 = m.a[2];
    RootTerms out;
    out.c4 = clip1((u - a3) / m.a[3]);
    out.uc3 = (K - 2.0 * a3 * u) / (2.0 * a2);
    out.s4 = std::sqrt(1.0 - out.c4 * out.c4);
    out.wx = a2 + out.uc3;
    return out;
}

double theta3(const ShortModel& m, double qz, double u, double uc3, const double* t3_ref) noexcept {
    if (t3_ref != nullptr && std::fabs(u) <= kUFreeMm) return *t3_ref;
    const double su = sign(u);
    return std::atan2(su * m.eps[1] * qz, su * uc3);
}

double theta2(const ShortModel& m, double at_q, double s4, double wx) noexcept {
    return at_q - std::atan2(-m.eps[1] * m.eps[2] * m.a[3] * s4, wx);
}

void branches4(const ShortModel& m, double t1, double x, double y, double z, const double* t3_ref,
               Branches4& out) noexcept {
    const Roots r = roots(m, x, y, z, t1);
    for (int k = 0; k < 2; ++k) {
        const double u = k == 0 ? r.u1 : r.u2;
        const RootTerms t = root_terms(m, r.K, u);
        const double t3 = theta3(m, r.qz, u, t.uc3, t3_ref);
        const double viol = violation(m, u, r.miss);
        for (int s = 0; s < 2; ++s) {
            const int j = 2 * k + s;
            const double s4 = s == 0 ? t.s4 : -t.s4;
            out.theta[j][0] = t1;
            out.theta[j][1] = theta2(m, r.at_q, s4, t.wx);
            out.theta[j][2] = t3;
            out.theta[j][3] = std::atan2(s4, t.c4);
            out.viol[j] = viol;
        }
    }
}

BranchState branch_state(const ShortModel& m, double t1, double x, double y, double z, int j, bool by_size,
                         const double* t3_ref) noexcept {
    const Roots r = roots(m, x, y, z, t1);
    double u;
    if (by_size) {
        u = j < 2 ? nmax(r.u1, r.u2) : -nmax(-r.u1, -r.u2);
    } else {
        u = j < 2 ? r.u1 : r.u2;
    }
    const RootTerms t = root_terms(m, r.K, u);
    BranchState out;
    out.qx = r.qx;
    out.qy = r.qy;
    out.qz = r.qz;
    out.K = r.K;
    out.u = u;
    out.c4 = t.c4;
    out.s4 = j % 2 == 0 ? t.s4 : -t.s4;
    out.uc3 = t.uc3;
    out.viol = violation(m, u, r.miss);
    out.theta[0] = t1;
    out.theta[1] = theta2(m, r.at_q, out.s4, t.wx);
    out.theta[2] = theta3(m, r.qz, u, t.uc3, t3_ref);
    out.theta[3] = std::atan2(out.s4, t.c4);
    return out;
}

Step gn_step(const ShortModel& m, double qx, double qy, double qz, double K, double u, double c4, double s4,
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
    if (fu == 0.0 || s4 == 0.0 || !std::isfinite(step)) return {0.0, kInf};
    return {step, H};
}

Step branch_gn_step(const ShortModel& m, double t1, double x, double y, double z, int j,
                    const double* shift) noexcept {
    const BranchState st = branch_state(m, t1, x, y, z, j, false, nullptr);
    double d[4];
    for (int i = 0; i < 4; ++i) {  // joint angles minus the reference, wrapped as batch.gn_step wraps them
        d[i] = wrap_angle(wrap_angle(st.theta[i] - m.offset[i]) - (shift[i] - m.offset[i]));
    }
    return gn_step(m, st.qx, st.qy, st.qz, st.K, st.u, st.c4, st.s4, st.uc3, d[0], d[1], d[2], d[3]);
}

Vec3 tip4(const ShortModel& m, double c1, double s1, double c2, double s2, double c3, double s3, double c4,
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

Vec3 tip2(const ShortModel& m, double c1, double s1, double c2, double s2) noexcept {
    const double px = m.a[0] + m.a[1] * c2;
    return {c1 * px, s1 * px, m.eps[0] * m.a[1] * s2};
}

Vec3 fk_theta(const ShortModel& m, const double* theta) noexcept {
    if (m.n == 2) return tip2(m, std::cos(theta[0]), std::sin(theta[0]), std::cos(theta[1]), std::sin(theta[1]));
    return tip4(m, std::cos(theta[0]), std::sin(theta[0]), std::cos(theta[1]), std::sin(theta[1]),
                std::cos(theta[2]), std::sin(theta[2]), std::cos(theta[3]), std::sin(theta[3]));
}

double fk_error(const ShortModel& m, const double* theta, double x, double y, double z) noexcept {
    const Vec3 t = fk_theta(m, theta);
    const double dx = t.x - x, dy = t.y - y, dz = t.z - z;
    return std::sqrt(dx * dx + dy * dy + dz * dz);
}

double k0(const ShortModel& m, double P2) noexcept {
    const double a1 = m.a[0], a2 = m.a[1], a3 = m.a[2], a4 = m.a[3];
    return P2 + a1 * a1 - a2 * a2 - a4 * a4 + a3 * a3;
}

CQuad c_quadratic_at(const ShortModel& m, double r, double K0, double u) noexcept {
    const double a2 = m.a[1], a3 = m.a[2];
    const double k1 = -2.0 * m.a[0] * r;
    const double a22r2 = 4.0 * a2 * a2 * (r * r);
    return {-k1 * k1 + a22r2, 4.0 * a3 * u * k1 - 2.0 * K0 * k1, m.L * u * u + 4.0 * a3 * u * K0 - K0 * K0 - a22r2};
}

void c_quadratics(const ShortModel& m, double r, double K0, CQuad out[3]) noexcept {
    const double k1 = -2.0 * m.a[0] * r;
    const double Lr2 = m.L * (r * r);
    out[0] = c_quadratic_at(m, r, K0, m.umin);
    out[1] = c_quadratic_at(m, r, K0, m.umax);
    out[2] = {k1 * k1 - Lr2, 2.0 * K0 * k1, K0 * K0 + Lr2};  // D(c) / (16 a2^2) = K^2 + L r^2 (1 - c^2)
}

double violation_at_c(const ShortModel& m, double c, double r, double K0) noexcept {
    const double K = K0 - 2.0 * m.a[0] * r * c;
    const double h = r * std::sqrt(nmax(1.0 - c * c, 0.0));
    const URoots u = u_roots(m, K, h);
    const double v1 = violation(m, u.u1, 0.0), v2 = violation(m, u.u2, 0.0);
    return (v1 <= v2 ? v1 : v2) + u.miss;
}

void c_breakpoints(const ShortModel& m, double r, double P2, double out[8]) noexcept {
    CQuad qs[3];
    c_quadratics(m, r, k0(m, P2), qs);
    out[0] = -1.0;
    out[1] = 1.0;
    int n = 2;
    for (const CQuad& q : qs) {
        const RealRoots rr = real_roots(q.a, q.b, q.c);
        const double v[2] = {rr.count ? rr.r1 : kNaN, rr.count ? rr.r2 : kNaN};
        for (double w : v) out[n++] = (std::isfinite(w) && std::fabs(w) <= 1.0) ? w : -1.0;
    }
    for (int i = 1; i < 8; ++i) {  // insertion sort (no NaN here)
        const double v = out[i];
        int k = i - 1;
        while (k >= 0 && out[k] > v) {
            out[k + 1] = out[k];
            --k;
        }
        out[k + 1] = v;
    }
}

void feasible_points(const ShortModel& m, double x, double y, double z, FeasiblePoints& out) noexcept {
    const double r = std::hypot(x, y);
    const double P2 = x * x + y * y + z * z;
    c_breakpoints(m, r, P2, out.c);
    for (int k = 0; k < 7; ++k) out.c[8 + k] = 0.5 * (out.c[k + 1] + out.c[k]);
    const double K0 = k0(m, P2);
    for (int k = 0; k < 15; ++k) out.viol[k] = violation_at_c(m, out.c[k], r, K0);
    out.phi = std::atan2(y, x);
}

void branches2(const ShortModel& m, double t1, double x, double y, double z, double theta[2],
               double& dist) noexcept {
    const Vec3 q = frame1(m, t1, x, y, z);
    theta[0] = t1;
    theta[1] = std::atan2(q.y, q.x);
    const double w = std::hypot(q.x, q.y) - m.a[1];
    dist = std::sqrt(q.z * q.z + w * w);
}

void nearest2(const ShortModel& m, double x, double y, double z, double t1_ref, Nearest2& out) noexcept {
    const double phi = std::atan2(y, x);
    const double t1[3] = {phi, phi + kPi, t1_ref};
    for (int k = 0; k < 3; ++k) branches2(m, t1[k], x, y, z, out.theta[k], out.dist[k]);
}

Nearest4 nearest4_closed(const ShortModel& m, double x, double y, double z, double t1_ref) noexcept {
    const double a1 = m.a[0], a2 = m.a[1];
    const double r = std::hypot(x, y);
    const double A = x * x + y * y + z * z - a1 * a1 + a2 * a2;
    const double wlo = -r - a1, whi = r - a1;
    const double az = std::fabs(z);
    double W[5] = {wlo, whi, 0.0, wlo, wlo};
    for (int kb = 0; kb < 2; ++kb) {
        const double b = kb == 0 ? 1.0 : -1.0;
        const double k = -b * a1 / a2;
        if (std::fabs(k) < 1.0) W[3 + kb] = k / std::sqrt(1.0 - k * k) * az;
    }
    double root[5];
    for (int i = 0; i < 5; ++i) {
        W[i] = std::fmin(std::fmax(W[i], wlo), whi);
        root[i] = std::sqrt(W[i] * W[i] + az * az);
    }
    double best = kInf, best_w = 0.0;
    int best_k = 0;
    for (int kb = 0; kb < 2; ++kb) {
        const double b = kb == 0 ? 1.0 : -1.0;
        double s[5];
        for (int i = 0; i < 5; ++i) s[i] = std::sqrt(nmax(A - 2.0 * a1 * W[i] - 2.0 * b * a2 * root[i], 0.0));
        for (int ku = 0; ku < 2; ++ku) {
            const double u = ku == 0 ? std::fabs(m.umax) : std::fabs(m.umin);
            int j = 0;
            double dj = std::fabs(s[0] - u);
            for (int i = 1; i < 5; ++i) {
                const double d = std::fabs(s[i] - u);
                if (d < dj) {
                    dj = d;
                    j = i;
                }
            }
            if (dj < best) {
                best = dj;
                best_w = W[j];
                best_k = 2 * ku + kb;
            }
        }
    }
    double t1 = t1_ref;
    if (r > 0.0) {
        const double phi = std::atan2(y, x);
        const double psi = std::acos(clip1((best_w + a1) / r));
        const double plus = phi + psi, minus = phi - psi;
        t1 = std::fabs(wrap_angle(plus - t1_ref)) <= std::fabs(wrap_angle(minus - t1_ref)) ? plus : minus;
    }
    // the nearest point of boundary torus best_k at t1 (batch._torus_configuration)
    const Vec3 q = frame1(m, t1, x, y, z);
    const double bb = best_k % 2 == 0 ? 1.0 : -1.0;
    const double ue = best_k < 2 ? m.umax : m.umin;
    const double su = ue >= 0 ? 1.0 : -1.0;
    Nearest4 out;
    out.theta[0] = t1;
    out.theta[1] = std::atan2(bb * q.y, bb * q.x);
    out.theta[2] = std::atan2(m.eps[1] * su * q.z, su * (bb * std::hypot(q.x, q.y) - a2));
    out.theta[3] = best_k < 2 ? 0.0 : kPi;
    out.dist = best;
    return out;
}

}  // namespace exact
}  // namespace snakeik
