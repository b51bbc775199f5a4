// The branch geometry of the exact solver (docs/exact_solver.md, eqs. 2-9): see exact_branch.hpp.
//
// Each formula keeps the operation order of Python's snakeik.ik.exact.branch / batch, so that the
// two agree to the last bits of their elementary functions.
#include "snakeik/exact_branch.hpp"

#include "branch_inline.hpp"

#include <cmath>
#include <cstring>
#include <limits>

namespace snakeik {
namespace exact {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using detail::clip1;
using detail::nmax;

// The same double, bit for bit.
inline bool same_bits(double a, double b) noexcept { return std::memcmp(&a, &b, sizeof(double)) == 0; }

}  // namespace

// The hot kernels are inline in branch_inline.hpp (the same operations, inlined into the solvers).
double wrap_angle(double a) noexcept { return detail::wrap_angle(a); }

void to_joint(const ShortModel& m, const double* theta, double* q) noexcept { detail::to_joint(m, theta, q); }

Quadratic quadratic_roots(double a, double b, double c) noexcept { return detail::quadratic_roots(a, b, c); }

RealRoots real_roots(double a, double b, double c) noexcept {
    RealRoots out;
    double scale = nmax(nmax(std::fabs(a), std::fabs(b)), std::fabs(c));
    if (!(scale > 0.0)) scale = 1.0;
    a /= scale;
    b /= scale;
    c /= scale;
    if (std::fabs(a) > 1e-13) {
        const Quadratic q = detail::quadratic_roots(a, b, c);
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
    return detail::frame1(m, t1, x, y, z);
}

URoots u_roots(const ShortModel& m, double K, double h) noexcept { return detail::u_roots(m, K, h); }

Roots roots(const ShortModel& m, double x, double y, double z, double t1) noexcept {
    return detail::roots(m, x, y, z, t1);
}

double violation(const ShortModel& m, double u, double miss) noexcept { return detail::violation(m, u, miss); }

RootTerms root_terms(const ShortModel& m, double K, double u) noexcept { return detail::root_terms(m, K, u); }

double theta3(const ShortModel& m, double qz, double u, double uc3, const double* t3_ref) noexcept {
    return detail::theta3(m, qz, u, uc3, t3_ref);
}

double theta2(const ShortModel& m, double at_q, double s4, double wx) noexcept {
    return detail::theta2(m, at_q, s4, wx);
}

void branches4(const ShortModel& m, double t1, double x, double y, double z, const double* t3_ref,
               Branches4& out) noexcept {
    detail::Eval4 e;
    detail::eval4(m, t1, x, y, z, t3_ref, e);
    for (int j = 0; j < 4; ++j) {
        detail::eval4_theta(e, t1, j, out.theta[j]);
        out.viol[j] = e.viol[j / 2];
    }
}

BranchState branch_state(const ShortModel& m, double t1, double x, double y, double z, int j, bool by_size,
                         const double* t3_ref) noexcept {
    const Roots r = detail::roots(m, x, y, z, t1);
    double u;
    if (by_size) {
        u = j < 2 ? nmax(r.u1, r.u2) : -nmax(-r.u1, -r.u2);
    } else {
        u = j < 2 ? r.u1 : r.u2;
    }
    const RootTerms t = detail::root_terms(m, r.K, u);
    BranchState out;
    out.qx = r.qx;
    out.qy = r.qy;
    out.qz = r.qz;
    out.K = r.K;
    out.u = u;
    out.c4 = t.c4;
    out.s4 = j % 2 == 0 ? t.s4 : -t.s4;
    out.uc3 = t.uc3;
    out.viol = detail::violation(m, u, r.miss);
    out.theta[0] = t1;
    out.theta[1] = detail::theta2(m, r.at_q, out.s4, t.wx);
    out.theta[2] = detail::theta3(m, r.qz, u, t.uc3, t3_ref);
    out.theta[3] = std::atan2(out.s4, t.c4);
    return out;
}

Step gn_step(const ShortModel& m, double qx, double qy, double qz, double K, double u, double c4, double s4,
             double uc3, double d1, double d2, double d3, double d4) noexcept {
    return detail::gn_step(m, qx, qy, qz, K, u, c4, s4, uc3, d1, d2, d3, d4);
}

Step branch_gn_step(const ShortModel& m, double t1, double x, double y, double z, int j,
                    const double* shift) noexcept {
    const BranchState st = branch_state(m, t1, x, y, z, j, false, nullptr);
    const Roots r{st.qx, st.qy, st.qz, st.K, 0.0, 0.0, 0.0, 0.0};
    RootTerms t;
    t.c4 = st.c4;
    t.uc3 = st.uc3;
    return detail::gn_step_of(m, r, st.u, t, st.s4, st.theta, shift);
}

Vec3 tip4(const ShortModel& m, double c1, double s1, double c2, double s2, double c3, double s3, double c4,
          double s4) noexcept {
    return detail::tip4(m, c1, s1, c2, s2, c3, s3, c4, s4);
}

Vec3 tip2(const ShortModel& m, double c1, double s1, double c2, double s2) noexcept {
    return detail::tip2(m, c1, s1, c2, s2);
}

Vec3 fk_theta(const ShortModel& m, const double* theta) noexcept { return detail::fk_theta(m, theta); }

double fk_error(const ShortModel& m, const double* theta, double x, double y, double z) noexcept {
    return detail::fk_error(m, theta, x, y, z);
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
    const URoots u = detail::u_roots(m, K, h);
    const double v1 = detail::violation(m, u.u1, 0.0), v2 = detail::violation(m, u.u2, 0.0);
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
    detail::feasible_points_at(m, x, y, z, std::hypot(x, y), std::atan2(y, x), out);
}

void detail::feasible_points_at(const ShortModel& m, double x, double y, double z, double r, double phi,
                                FeasiblePoints& out) noexcept {
    const double P2 = x * x + y * y + z * z;
    c_breakpoints(m, r, P2, out.c);
    for (int k = 0; k < 7; ++k) out.c[8 + k] = 0.5 * (out.c[k + 1] + out.c[k]);
    const double K0 = k0(m, P2);
    // absent roots repeat -1 (and a midpoint of two equal breakpoints equals them): one evaluation per value
    for (int k = 0; k < 8; ++k)
        out.viol[k] = k > 0 && same_bits(out.c[k], out.c[k - 1]) ? out.viol[k - 1] : violation_at_c(m, out.c[k], r, K0);
    for (int k = 8; k < 15; ++k) {
        if (same_bits(out.c[k], out.c[k - 8]))
            out.viol[k] = out.viol[k - 8];
        else if (k > 8 && same_bits(out.c[k], out.c[k - 1]))
            out.viol[k] = out.viol[k - 1];
        else
            out.viol[k] = violation_at_c(m, out.c[k], r, K0);
    }
    out.phi = phi;
}

void branches2(const ShortModel& m, double t1, double x, double y, double z, double theta[2],
               double& dist) noexcept {
    const Vec3 q = detail::frame1(m, t1, x, y, z);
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
    const double r = std::hypot(x, y);
    return detail::nearest4_at(m, x, y, z, r, r > 0.0 ? std::atan2(y, x) : 0.0, t1_ref);
}

Nearest4 detail::nearest4_at(const ShortModel& m, double x, double y, double z, double r, double phi,
                             double t1_ref, double* cs1) noexcept {
    const double a1 = m.a[0], a2 = m.a[1];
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
        W[i] = detail::fmin(detail::fmax(W[i], wlo), whi);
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
        const double psi = std::acos(clip1((best_w + a1) / r));
        const double plus = phi + psi, minus = phi - psi;
        t1 = std::fabs(detail::wrap_angle(plus - t1_ref)) <= std::fabs(detail::wrap_angle(minus - t1_ref)) ? plus : minus;
    }
    // the nearest point of boundary torus best_k at t1 (batch._torus_configuration)
    const double c1 = std::cos(t1), s1 = std::sin(t1);
    if (cs1 != nullptr) {
        cs1[0] = c1;
        cs1[1] = s1;
    }
    const Vec3 q = detail::frame1_cs(m, c1, s1, x, y, z);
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
