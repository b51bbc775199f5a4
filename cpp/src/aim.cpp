// Aiming the tool with the insertion stage as the fifth joint (aim.hpp, docs/aiming.md eqs. A1-A6).
#include "snakeik/aim.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "snakeik/batch.hpp"
#include "snakeik/kinematics.hpp"
#include "aim_common.hpp"
#include "dense_solve.hpp"

namespace snakeik {
namespace {

using aim::detail::angle_between;
using aim::detail::clampd;
using aim::detail::kPi;
using aim::detail::wrap;
constexpr int kMaxBreaks = 40;
constexpr int kIllinoisSteps = 80;
constexpr int kDescentSteps = 40;
constexpr int kDescentStarts = 6;
constexpr int kGridStarts = 18;  // the grid of the unreachable case: 3 stage values x 2 azimuths x 3 theta2
constexpr int kSeedSteps = 12;   // descent steps from each start before the best goes on
constexpr int kPolishSteps = 30;  // Gauss-Newton steps of a root's polish at most (stopped at rounding)
constexpr double kBreakpointG = 1e-4;
constexpr double kTangentG = 1e-9;     // an extremum of g this close to zero is tried as a double root  // |u . z3| at a breakpoint below which its poses are polished and tried
constexpr double kFixedStageG = 1e-8;  // |u . z3| at a fixed stage below which its pose is polished and tried
constexpr double kAcceptMm = 1e-7, kAcceptRad = 1e-8;  // a polished root is a solution within these
constexpr int kGoldenSteps = 20;
constexpr double kSlopeReach = 0.25;  // dips(): |g| below this many (|g'(s0)| + |g'(s1)|) h is searched
constexpr int kMaxDepth = 24;         // halvings of one base interval
constexpr double kMaxChord = 0.1;     // largest joint chord of a leaf interval (~0.1 rad)
constexpr double kGolden = 0.6180339887498949;  // (sqrt 5 - 1) / 2


// One 3x3 rotation, column-major by axis: x, y, z columns.
struct Rot {
    double x[3], y[3], z[3];
};

// R = Rz(theta) Rx(alpha) with cos(alpha) = 0, sin(alpha) = e:  x = (c, s, 0), y = (0, 0, e), z = (s e, -c e, 0).
inline void mul_link(const Rot& r, double c, double s, double e, Rot& out) noexcept {
    for (int k = 0; k < 3; ++k) {
        out.x[k] = c * r.x[k] + s * r.y[k];
        out.y[k] = e * r.z[k];
        out.z[k] = e * (s * r.x[k] - c * r.y[k]);
    }
}

// The wrist point at stage s: the c-quadratic of eq. A3 for the wrist w_s = w - s e_x seen from frame 0.
struct WristAt {
    double x = 0, y = 0, z = 0, r = 0, cphi = 1, sphi = 0;
    double c[2] = {0, 0};  // the roots, c[0] <= c[1]
    double disc = 0;       // the discriminant of eq. A3 (< 0: no root)
};

inline void wrist_at(const ShortModel& m, const double* w, double s, WristAt& o) noexcept {
    const double a1 = m.a[0], a2 = m.a[1], a3 = m.a[2];
    o.x = w[0] - s;
    o.y = w[1];
    o.z = w[2];
    o.r = std::sqrt(o.x * o.x + o.y * o.y);
    if (o.r > 0) {
        o.cphi = o.x / o.r;
        o.sphi = o.y / o.r;
    } else {
        o.cphi = 1;
        o.sphi = 0;
    }
    const double r = o.r;
    // eq. A3: A c^2 + B c + C = 0, the wrist at distance a2 +- a3 ... from O1 (links 2-3 as a 2-link chain)
    const double K0 = r * r + o.z * o.z + a1 * a1 - a2 * a2 - a3 * a3;
    const double A = 4.0 * r * r * (a1 * a1 - a2 * a2);
    const double B = -4.0 * a1 * r * K0;
    const double C = K0 * K0 + 4.0 * a2 * a2 * (r * r - a3 * a3);
    o.disc = B * B - 4.0 * A * C;
    const double sq = std::sqrt(std::max(o.disc, 0.0));
    const double qq = -0.5 * (B + std::copysign(sq, B));
    double c0, c1;
    if (A != 0.0 && qq != 0.0) {
        c0 = qq / A;
        c1 = C / qq;
    } else if (A != 0.0) {
        c0 = c1 = -B / (2.0 * A);
    } else if (B != 0.0) {
        c0 = c1 = -C / B;  // a1 = a2: linear
    } else {
        c0 = c1 = 2.0;  // r = 0: theta1 free (a degenerate stage value; no branch)
    }
    o.c[0] = std::min(c0, c1);
    o.c[1] = std::max(c0, c1);
}

// Branch (k, sg) of the wrist at s: cos/sin of theta1..theta3 (eq. A3 back-substituted), clamped onto the
// branch's end where the root just left [-1, 1] or the discriminant just went negative (segment ends).
struct Joints3 {
    double c[3], s[3];
};

inline void branch_joints(const ShortModel& m, const WristAt& o, int k, int sg, Joints3& j) noexcept {
    const double a1 = m.a[0], a2 = m.a[1], a3 = m.a[2];
    const double e1 = m.eps[0], e2 = m.eps[1];
    const double c = std::min(1.0, std::max(-1.0, o.c[k]));
    const double sn = sg * std::sqrt(std::max(0.0, 1.0 - c * c));
    // theta1 = phi + atan2(sn, c)
    const double c1 = o.cphi * c - o.sphi * sn, s1 = o.sphi * c + o.cphi * sn;
    const double rho1 = o.x * c1 + o.y * s1, sig1 = -o.x * s1 + o.y * c1;
    const double qx = rho1 - a1, qy = e1 * o.z, qz = -e1 * sig1;  // eq. 2
    double c3 = (qx * qx + qy * qy + qz * qz - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
    double s3 = e2 * qz / a3;
    const double n3 = std::sqrt(c3 * c3 + s3 * s3);
    if (n3 > 0) {
        c3 /= n3;
        s3 /= n3;
    } else {
        c3 = 1;
    }
    // theta2 = atan2(qy, qx) - atan2(0, a2 + a3 c3)
    const double nq = std::sqrt(qx * qx + qy * qy);
    double c2 = nq > 0 ? qx / nq : 1.0, s2 = nq > 0 ? qy / nq : 0.0;
    if (a2 + a3 * c3 < 0) {
        c2 = -c2;
        s2 = -s2;
    }
    j.c[0] = c1;
    j.s[0] = s1;
    j.c[1] = c2;
    j.s[1] = s2;
    j.c[2] = c3;
    j.s[2] = s3;
}

// The rotation of frame 3 (DH angles theta = q + offset) from cos/sin.
inline void frame3(const ShortModel& m, const Joints3& j, Rot& r) noexcept {
    Rot a{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, b{};
    mul_link(a, j.c[0], j.s[0], m.eps[0], b);
    mul_link(b, j.c[1], j.s[1], m.eps[1], a);
    mul_link(a, j.c[2], j.s[2], m.eps[2], r);
}

// Branch (k, sg) at stage s: cos/sin of theta1..theta3 and the rotation of frame 3.
inline void branch_frame(const ShortModel& m, const double* w, double s, int k, int sg, Joints3& j, Rot& r) noexcept {
    WristAt o;
    wrist_at(m, w, s, o);
    branch_joints(m, o, k, sg, j);
    frame3(m, j, r);
}

// eq. A4: g = u . z3 on branch (k, sg) at stage s.
inline double g_at(const ShortModel& m, const double* w, const double* u, double s, int k, int sg) noexcept {
    Joints3 j;
    Rot r;
    branch_frame(m, w, s, k, sg, j, r);
    return u[0] * r.z[0] + u[1] * r.z[1] + u[2] * r.z[2];
}

// g and dg/ds on branch (k, sg) at stage s.  The wrist stays on w while s moves: J3 dtheta/ds = -e_x, with
// J3's columns z_{i-1} x (O3 - o_{i-1}) (links 1-3); and dz3/dtheta_i = z_{i-1} x z3.
inline void g_slope_at(const ShortModel& m, const double* w, const double* u, double s, int k, int sg, double& g,
                       double& dg, Joints3& j) noexcept {
    WristAt o;
    wrist_at(m, w, s, o);
    branch_joints(m, o, k, sg, j);
    Rot r0{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, r1{}, r2{}, r3{};
    mul_link(r0, j.c[0], j.s[0], m.eps[0], r1);
    mul_link(r1, j.c[1], j.s[1], m.eps[1], r2);
    mul_link(r2, j.c[2], j.s[2], m.eps[2], r3);
    const Rot* fr[3] = {&r0, &r1, &r2};
    double org[4][3] = {{0, 0, 0}, {}, {}, {}};
    const Rot* after[3] = {&r1, &r2, &r3};
    for (int i = 0; i < 3; ++i)
        for (int c = 0; c < 3; ++c) org[i + 1][c] = org[i][c] + m.a[i] * after[i]->x[c];
    double J[3][3], dz[3][3];
    for (int i = 0; i < 3; ++i) {
        const double* z = fr[i]->z;
        const double d[3] = {org[3][0] - org[i][0], org[3][1] - org[i][1], org[3][2] - org[i][2]};
        J[0][i] = z[1] * d[2] - z[2] * d[1];
        J[1][i] = z[2] * d[0] - z[0] * d[2];
        J[2][i] = z[0] * d[1] - z[1] * d[0];
        const double* z3 = r3.z;
        dz[i][0] = z[1] * z3[2] - z[2] * z3[1];
        dz[i][1] = z[2] * z3[0] - z[0] * z3[2];
        dz[i][2] = z[0] * z3[1] - z[1] * z3[0];
    }
    g = u[0] * r3.z[0] + u[1] * r3.z[1] + u[2] * r3.z[2];
    // Cramer's rule for J3 t = -e_x
    const double det = J[0][0] * (J[1][1] * J[2][2] - J[1][2] * J[2][1]) -
                       J[0][1] * (J[1][0] * J[2][2] - J[1][2] * J[2][0]) +
                       J[0][2] * (J[1][0] * J[2][1] - J[1][1] * J[2][0]);
    if (!(std::fabs(det) > 0)) {
        dg = std::numeric_limits<double>::infinity();
        return;
    }
    const double t[3] = {-(J[1][1] * J[2][2] - J[1][2] * J[2][1]) / det, (J[1][0] * J[2][2] - J[1][2] * J[2][0]) / det,
                         -(J[1][0] * J[2][1] - J[1][1] * J[2][0]) / det};
    dg = 0;
    for (int i = 0; i < 3; ++i) dg += t[i] * (u[0] * dz[i][0] + u[1] * dz[i][1] + u[2] * dz[i][2]);
}

inline bool branch_valid(const WristAt& o, int k) noexcept { return o.disc >= 0 && o.c[k] >= -1.0 && o.c[k] <= 1.0; }

// The pose of branch (k, sg) at s: theta1..theta3 from the branch, theta4 turns x3 onto u (eq. A4).
inline void pose_at(const ShortModel& m, const double* w, const double* u, double s, int k, int sg,
                    AimPose& p) noexcept {
    Joints3 j;
    Rot r;
    branch_frame(m, w, s, k, sg, j, r);
    const double ux = u[0] * r.x[0] + u[1] * r.x[1] + u[2] * r.x[2];
    const double uy = u[0] * r.y[0] + u[1] * r.y[1] + u[2] * r.y[2];
    const double th[4] = {std::atan2(j.s[0], j.c[0]), std::atan2(j.s[1], j.c[1]), std::atan2(j.s[2], j.c[2]),
                          std::atan2(uy, ux)};
    for (int i = 0; i < 4; ++i) p.q[i] = wrap(th[i] - m.offset[i]);
    p.s = s;
}

// One point of a branch: the stage, g and dg/ds there, and cos/sin of theta1..theta3.
struct Sample {
    double s, g, dg;
    Joints3 j;
};

inline Sample sample_at(const ShortModel& m, const double* w, const double* u, double s, int k, int sg) noexcept {
    Sample out;
    out.s = s;
    g_slope_at(m, w, u, s, k, sg, out.g, out.dg, out.j);
    return out;
}

// The largest chord |(cos, sin) change| of theta1..theta3 between two samples (2 sin(dtheta / 2)).
inline double chord(const Sample& a, const Sample& b) noexcept {
    double c = 0;
    for (int i = 0; i < 3; ++i) {
        const double dc = a.j.c[i] - b.j.c[i], ds = a.j.s[i] - b.j.s[i];
        c = std::max(c, dc * dc + ds * ds);
    }
    return std::sqrt(c);
}

// Whether g may cross zero twice on [s0, s1] though g(s0) = g0 and g(s1) = g1 have one sign: the Hermite cubic of
// (g0, d0), (g1, d1) turns toward zero and back inside (an interior minimum of |c|), or the slopes are not
// finite (a branch end).
inline bool dips(double s0, double g0, double d0, double s1, double g1, double d1) noexcept {
    if (!std::isfinite(d0) || !std::isfinite(d1)) return true;
    const double h = s1 - s0, m0 = d0 * h, m1 = d1 * h;
    // g small against what its slopes can change over the interval: the cubic may not resolve a shallow dip
    if (std::min(std::fabs(g0), std::fabs(g1)) < kSlopeReach * (std::fabs(m0) + std::fabs(m1))) return true;
    // c(t) = g0 h00 + m0 h10 + g1 h01 + m1 h11; c'(t) = A t^2 + B t + C
    const double A = 6 * g0 + 3 * m0 - 6 * g1 + 3 * m1, B = -6 * g0 - 4 * m0 + 6 * g1 - 2 * m1, C = m0;
    double ts[2];
    int nt = 0;
    if (A != 0) {
        const double disc = B * B - 4 * A * C;
        if (disc < 0) return false;
        const double sq = std::sqrt(disc), q = -0.5 * (B + std::copysign(sq, B));
        ts[nt++] = q / A;
        if (q != 0) ts[nt++] = C / q;
    } else if (B != 0) {
        ts[nt++] = -C / B;
    }
    const double sgn = g0 > 0 ? 1.0 : -1.0;
    for (int i = 0; i < nt; ++i) {
        const double t = ts[i];
        if (!(t > 0 && t < 1)) continue;
        // a turn of g toward zero: sgn * c has a local minimum at t (c'' = 2 A t + B has the sign of sgn)
        if (sgn * (2 * A * t + B) > 0) return true;
    }
    return false;
}

// The same question for a leaf that ends at a segment end s_e (a branch end: there dtheta/ds is infinite and g
// goes as sqrt(|s - s_e|)): in tau = sqrt(|s - s_e|) g is smooth; the quadratic through g_e at tau = 0 and
// (g_x, dg/dtau) at the interior sample turns toward zero and back inside, or the interior slope is not finite.
inline bool dips_at_end(double se, double ge, double sx, double gx, double dx) noexcept {
    if (!std::isfinite(dx)) return true;
    const double tx = std::sqrt(std::fabs(sx - se));
    if (!(tx > 0)) return false;
    const double dtau = dx * 2.0 * tx * (sx > se ? 1.0 : -1.0);  // ds/dtau = +-2 tau
    const double c = (dtau * tx - (gx - ge)) / (tx * tx), b = dtau - 2.0 * c * tx;
    if (c == 0) return false;
    const double ts = -b / (2.0 * c);
    const double sgn = ge > 0 ? 1.0 : (ge < 0 ? -1.0 : (gx > 0 ? 1.0 : -1.0));
    return ts > 0 && ts < tx && sgn * c > 0;
}

// eq. A5: the stage values where a branch starts or ends.  In R = r^2 (r: the wrist's distance from joint 1's
// axis): a root reaches c = +-1 where (r -+ a1)^2 + z^2 = (a2 +- a3)^2, the two roots meet where
// (R + m0)^2 = 4 (a1^2 - a2^2)(R - a3^2); each R >= y^2 is s = x -+ sqrt(R - y^2).  Also s = x (r smallest).
int breakpoints(const ShortModel& m, const double* w, double s_lo, double s_hi, double* out) noexcept {
    const double a1 = m.a[0], a2 = m.a[1], a3 = m.a[2];
    const double x = w[0], y = w[1], z = w[2];
    double R[12];
    int nR = 0;
    for (int pm = -1; pm <= 1; pm += 2) {
        const double L = a2 + pm * a3;
        const double h = L * L - z * z;
        if (h < -1e-12 * L * L) continue;  // (a wrist at the top of its reach, h = 0, may round below zero)
        const double sh = std::sqrt(std::max(h, 0.0));
        const double cands[4] = {a1 + sh, a1 - sh, -a1 + sh, -a1 - sh};
        for (double r : cands)
            if (r >= 0) R[nR++] = r * r;
    }
    const double D = a1 * a1 - a2 * a2, m0 = z * z + a1 * a1 - a2 * a2 - a3 * a3;
    // R^2 + (2 m0 - 4 D) R + m0^2 + 4 D a3^2 = 0
    const double b = 2.0 * m0 - 4.0 * D, c = m0 * m0 + 4.0 * D * a3 * a3;
    const double disc = b * b - 4.0 * c;
    if (disc >= -1e-12 * b * b) {
        const double sq = std::sqrt(std::max(disc, 0.0));
        const double q = -0.5 * (b + std::copysign(sq, b));
        R[nR++] = q;
        if (q != 0) R[nR++] = c / q;
    }
    int n = 0;
    out[n++] = s_lo;
    out[n++] = s_hi;
    if (x > s_lo && x < s_hi) out[n++] = x;
    for (int i = 0; i < nR; ++i) {
        const double t = R[i] - y * y;
        if (!(t >= -1e-12 * std::max(R[i], 1.0))) continue;
        const double st = std::sqrt(std::max(t, 0.0));
        const double ss[2] = {x - st, x + st};
        for (double v : ss)
            if (v > s_lo && v < s_hi && n < kMaxBreaks) out[n++] = v;
    }
    std::sort(out, out + n);
    return n;
}

// Illinois regula falsi on a function f with f(a) = fa and f(b) = fb of opposite signs.  `eval(x, fx)` sets fx =
// f(x) and returns true to stop at x.  Ends at an exact zero or a stop (hit, at `last`), or when the bracket
// [a, b] is at rounding, or after kIllinoisSteps steps; `last` is the last point evaluated.
struct Bracket {
    double a, fa, b, fb, last;
    bool hit;
};

template <class Eval>
Bracket illinois(const Eval& eval, double a, double fa, double b, double fb) noexcept {
    Bracket r{a, fa, b, fb, a, false};
    int side = 0;
    for (int it = 0; it < kIllinoisSteps; ++it) {
        double c = (r.a * r.fb - r.b * r.fa) / (r.fb - r.fa);
        if (!(c > std::min(r.a, r.b) && c < std::max(r.a, r.b))) c = 0.5 * (r.a + r.b);
        double fc;
        const bool stop = eval(c, fc);
        r.last = c;
        if (stop || fc == 0) {
            r.hit = true;
            return r;
        }
        if ((fc < 0) == (r.fb < 0)) {
            r.b = c;
            r.fb = fc;
            if (side == -1) r.fa *= 0.5;
            side = -1;
        } else {
            r.a = c;
            r.fa = fc;
            if (side == 1) r.fb *= 0.5;
            side = 1;
        }
        if (std::fabs(r.b - r.a) <= 4e-16 * std::max(1.0, std::fabs(r.a) + std::fabs(r.b))) break;
    }
    return r;
}

// The root of g on branch (k, sg) in [sa, sb], g(sa) = ga and g(sb) = gb of opposite signs (or one zero).
double refine(const ShortModel& m, const double* w, const double* u, int k, int sg, double sa, double ga, double sb,
              double gb) noexcept {
    if (ga == 0) return sa;
    if (gb == 0) return sb;
    const Bracket r = illinois(
        [&](double x, double& gx) {
            gx = g_at(m, w, u, x, k, sg);
            return false;
        },
        sa, ga, sb, gb);
    if (r.hit) return r.last;
    return std::fabs(r.fa) < std::fabs(r.fb) ? r.a : r.b;
}

inline double unit_dot(const double* a, const double* b) noexcept { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// The tip and the tool axis of pose p on the robot's own chain (base frame: the stage moves along x).
void pose_tip(const AimModel& am, const AimPose& p, double* tip, double* axis) noexcept {
    double frames[5 * 16];
    fk_frames(am.chain, p.q, frames);
    const double* t = frames + 4 * 16;
    tip[0] = t[3] + p.s;
    tip[1] = t[7];
    tip[2] = t[11];
    axis[0] = t[0];
    axis[1] = t[4];
    axis[2] = t[8];
}


// Residual (6) of pose p: tip - target (mm) and a4 (axis - u) (mm), and its cost.
double residual(const AimModel& am, const AimPose& p, const double* target, const double* u, double* res) noexcept {
    double tip[3], axis[3];
    pose_tip(am, p, tip, axis);
    const double l = am.m.a[3];
    double c = 0;
    for (int k = 0; k < 3; ++k) {
        res[k] = tip[k] - target[k];
        res[3 + k] = l * (axis[k] - u[k]);
    }
    for (int k = 0; k < 6; ++k) c += res[k] * res[k];
    return c;
}


void clamp_pose(const AimModel& am, double s_lo, double s_hi, AimPose& p) noexcept {
    for (int i = 0; i < 4; ++i) p.q[i] = clampd(p.q[i], am.m.lower[i], am.m.upper[i]);
    p.s = clampd(p.s, s_lo, s_hi);
}

// Projected damped Gauss-Newton on |dp|^2 + (a4 |du|)^2 (the Jacobian: joint i moves the tip by
// z_{i-1} x (tip - o_{i-1}) and the axis by z_{i-1} x axis; the stage moves the tip along x).
AimPose descend(const AimModel& am, AimPose p, const double* target, const double* u, double s_lo, double s_hi,
                bool clamp_joints, int steps, double stop_sq = 0.0) noexcept {
    auto clamp = [&](AimPose& x) {
        if (clamp_joints) {
            clamp_pose(am, s_lo, s_hi, x);
        } else {
            x.s = clampd(x.s, s_lo, s_hi);
        }
    };
    clamp(p);
    double res[6];
    double cost = residual(am, p, target, u, res);
    double lambda = 1e-4;
    const double l = am.m.a[3];
    for (int it = 0; it < steps && cost > stop_sq; ++it) {
        double frames[5 * 16];
        fk_frames(am.chain, p.q, frames);
        const double* tf = frames + 4 * 16;
        const double tip[3] = {tf[3] + p.s, tf[7], tf[11]}, axis[3] = {tf[0], tf[4], tf[8]};
        double J[6][5];
        for (int i = 0; i < 4; ++i) {
            const double* f = frames + i * 16;
            const double z[3] = {f[2], f[6], f[10]}, o[3] = {f[3] + p.s, f[7], f[11]};
            const double d[3] = {tip[0] - o[0], tip[1] - o[1], tip[2] - o[2]};
            J[0][i] = z[1] * d[2] - z[2] * d[1];
            J[1][i] = z[2] * d[0] - z[0] * d[2];
            J[2][i] = z[0] * d[1] - z[1] * d[0];
            J[3][i] = l * (z[1] * axis[2] - z[2] * axis[1]);
            J[4][i] = l * (z[2] * axis[0] - z[0] * axis[2]);
            J[5][i] = l * (z[0] * axis[1] - z[1] * axis[0]);
        }
        J[0][4] = 1;
        for (int k = 1; k < 6; ++k) J[k][4] = 0;
        bool improved = false;
        for (int tries = 0; tries < 8 && !improved; ++tries) {
            double A[5][5], b[5];
            double tr = 0;
            for (int r = 0; r < 5; ++r) {
                for (int c = 0; c < 5; ++c) {
                    double v = 0;
                    for (int k = 0; k < 6; ++k) v += J[k][r] * J[k][c];
                    A[r][c] = v;
                }
                tr += A[r][r];
                double v = 0;
                for (int k = 0; k < 6; ++k) v -= J[k][r] * res[k];
                b[r] = v;
            }
            for (int r = 0; r < 5; ++r) A[r][r] += lambda * tr / 5.0 + 1e-300;
            if (!detail::solve_dense(&A[0][0], b, 5)) {
                lambda *= 10;
                continue;
            }
            AimPose n = p;
            for (int i = 0; i < 4; ++i) n.q[i] += b[i];
            n.s += b[4];
            clamp(n);
            double rn[6];
            const double cn = residual(am, n, target, u, rn);
            if (cn < cost) {
                p = n;
                cost = cn;
                for (int k = 0; k < 6; ++k) res[k] = rn[k];
                lambda = std::max(lambda * 0.1, 1e-15);
                improved = true;
            } else {
                lambda *= 10;
            }
        }
        if (!improved) break;
    }
    return p;
}

// The smallest capsule-sphere clearance of pose p (the stage's point first), mm; +inf without spheres.
double min_clearance(const AimModel& am, const AimPose& p, const AimOptions& opt) noexcept {
    if (!aim::detail::has_obstacles(opt)) return aim::detail::kInf;
    double pts[5 * 3];
    fk_points(am.chain, p.q, pts);
    for (int i = 0; i < 5; ++i) pts[3 * i] += p.s;
    return aim::detail::capsule_clearance(pts, 4, opt);
}

double criterion_cost(const AimModel& am, const AimPose& p, const double* ref, Criterion crit,
                      const AimOptions& opt) noexcept {
    const double d = aim::detail::pose_distance_sq(p.q, ref, 4, p.s, ref[4], am.m.scale);
    const double lim = crit == Criterion::Limits ? aim::detail::limits_cost(am.m.lower, am.m.upper, 4, p.q) : 0.0;
    const double clr = crit == Criterion::Clearance ? min_clearance(am, p, opt) : 0.0;
    return aim::detail::criterion_cost(crit, d, lim, clr);
}

}  // namespace

bool make_aim_model(const Chain& chain, double ins_lo, double ins_hi, AimModel& out) noexcept {
    if (chain.n() != 4 || !(ins_lo <= ins_hi) || std::isnan(ins_lo) || std::isnan(ins_hi)) return false;
    ShortModel m;
    if (!make_short_model(chain, m) || m.n != 4) return false;
    out.m = m;
    out.chain = chain;
    out.chain.base = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    out.ins_lo = ins_lo;
    out.ins_hi = ins_hi;
    return true;
}

int aim_short_all(const AimModel& am, const double* target, const double* direction, double s_lo, double s_hi,
                  int samples, AimPose* out, int cap) noexcept {
    const ShortModel& m = am.m;
    const double* u = direction;
    const double w[3] = {target[0] - m.a[3] * u[0], target[1] - m.a[3] * u[1], target[2] - m.a[3] * u[2]};  // eq. A1
    const double reach = m.a[0] + m.a[1] + m.a[2];
    const double lo = std::max(s_lo, w[0] - reach - 1.0), hi = std::min(s_hi, w[0] + reach + 1.0);
    if (!(lo <= hi)) return 0;
    samples = std::min(std::max(samples, 4), kMaxAimSamples);
    double br[kMaxBreaks];
    const int nb = breakpoints(m, w, lo, hi, br);
    int found = 0;
    AimPose roots[kMaxAimSolutions];
    const double polish_stop_sq = (1e-13 * m.scale) * (1e-13 * m.scale);
    auto add = [&](const AimPose& raw) {
        // Newton steps on the robot's own chain take the closed form's root to rounding (it loses digits next to a
        // branch end, where c -> +-1, and on typed twists); a bracket that does not converge is not a solution.
        AimPose p = descend(am, raw, target, u, lo, hi, false, kPolishSteps, polish_stop_sq);
        for (int i = 0; i < 4; ++i) p.q[i] = wrap(p.q[i]);
        double res[6];
        residual(am, p, target, u, res);
        const double e_mm = std::sqrt(res[0] * res[0] + res[1] * res[1] + res[2] * res[2]);
        const double e_u = std::sqrt(res[3] * res[3] + res[4] * res[4] + res[5] * res[5]) / m.a[3];
        if (!(e_mm <= kAcceptMm && e_u <= kAcceptRad)) return;
        // the same pose found from two segments or two joining branches (a root at a segment end) counts once
        for (int i = 0; i < std::min(found, kMaxAimSolutions); ++i) {
            double d = std::fabs(roots[i].s - p.s) / m.scale;
            for (int j = 0; j < 4; ++j) d = std::max(d, std::fabs(wrap(roots[i].q[j] - p.q[j])));
            if (d < 1e-7) return;
        }
        if (found < kMaxAimSolutions) roots[found] = p;
        ++found;
    };
    int k = 0, sg = 1;  // the branch being searched (set by the loops below)
    auto root_in = [&](double s0, double g0, double s1, double g1) {
        AimPose p;
        pose_at(m, w, u, refine(m, w, u, k, sg, s0, g0, s1, g1), k, sg, p);
        add(p);
    };
    auto leaf = [&](const Sample& left, const Sample& right, bool left_end, bool right_end) {
        const double g0 = left.g, g1 = right.g;
        if ((g0 <= 0 && g1 >= 0) || (g0 >= 0 && g1 <= 0)) {
            root_in(left.s, g0, right.s, g1);
            return;
        }
        // No sign change: two roots may still lie between the ends (a near tangency).  Where the cubic through g
        // and dg/ds at both ends turns toward zero and back, find that extremum of g (golden section); if it
        // crosses zero, bracket both roots.
        const bool turn = left_end    ? dips_at_end(left.s, g0, right.s, g1, right.dg)
                          : right_end ? dips_at_end(right.s, g1, left.s, g0, left.dg)
                                      : dips(left.s, g0, left.dg, right.s, g1, right.dg);
        if (!turn) return;
        const double sgn = g0 > 0 ? 1.0 : -1.0;  // minimise sgn * g: the extremum toward zero
        double xe, fe;
        if (std::isfinite(left.dg) && std::isfinite(right.dg) && sgn * left.dg < 0 && sgn * right.dg > 0) {
            // one turn, bracketed by the slopes: Illinois on dg/ds (stopping where g has crossed zero already)
            const Bracket r = illinois(
                [&](double x, double& dx) {
                    double gx;
                    Joints3 jx;
                    g_slope_at(m, w, u, x, k, sg, gx, dx, jx);
                    return sgn * gx <= 0 || !std::isfinite(dx);
                },
                left.s, left.dg, right.s, right.dg);
            xe = r.last;
            fe = sgn * g_at(m, w, u, xe, k, sg);
        } else {
            double x0 = left.s, x3 = right.s;
            double x1 = x3 - kGolden * (x3 - x0), x2 = x0 + kGolden * (x3 - x0);
            double f1 = sgn * g_at(m, w, u, x1, k, sg), f2 = sgn * g_at(m, w, u, x2, k, sg);
            for (int it = 0; it < kGoldenSteps && f1 > 0 && f2 > 0; ++it) {
                if (f1 < f2) {
                    x3 = x2;
                    x2 = x1;
                    f2 = f1;
                    x1 = x3 - kGolden * (x3 - x0);
                    f1 = sgn * g_at(m, w, u, x1, k, sg);
                } else {
                    x0 = x1;
                    x1 = x2;
                    f1 = f2;
                    x2 = x0 + kGolden * (x3 - x0);
                    f2 = sgn * g_at(m, w, u, x2, k, sg);
                }
            }
            xe = f1 < f2 ? x1 : x2;
            fe = std::min(f1, f2);
        }
        if (fe > kTangentG) return;  // g keeps its sign: no root here
        if (fe >= 0) {  // a tangency (a double root) to rounding: its pose is polished and verified by add()
            AimPose p;
            pose_at(m, w, u, xe, k, sg, p);
            add(p);
            return;
        }
        root_in(left.s, g0, xe, sgn * fe);
        root_in(xe, sgn * fe, right.s, g1);
    };
    if (!(hi > lo)) {
        // a fixed stage (s_lo = s_hi): four joints for five constraints; a solution only where g vanishes there
        WristAt o;
        wrist_at(m, w, lo, o);
        for (k = 0; k < 2; ++k) {
            if (!branch_valid(o, k)) continue;
            for (sg = -1; sg <= 1; sg += 2) {
                if (!(std::fabs(g_at(m, w, u, lo, k, sg)) <= kFixedStageG)) continue;
                AimPose p;
                pose_at(m, w, u, lo, k, sg, p);
                add(p);
            }
        }
    }
    // An isolated solution sits on a breakpoint itself (e.g. links 2-3 stretched straight up: the wrist at the
    // top of its reach, where a feasible interval shrinks to one stage value); try every branch there.
    for (int b = 0; b < nb; ++b) {
        for (k = 0; k < 2; ++k) {
            for (sg = -1; sg <= 1; sg += 2) {
                if (!(std::fabs(g_at(m, w, u, br[b], k, sg)) <= kBreakpointG)) continue;
                AimPose p;
                pose_at(m, w, u, br[b], k, sg, p);
                add(p);  // polished and verified: a pose that does not converge is dropped
            }
        }
    }
    for (int b = 0; b + 1 < nb; ++b) {
        const double sa = br[b], sb = br[b + 1];
        if (!(sb > sa)) continue;
        WristAt mid;
        wrist_at(m, w, 0.5 * (sa + sb), mid);
        for (k = 0; k < 2; ++k) {
            if (!branch_valid(mid, k)) continue;
            for (sg = -1; sg <= 1; sg += 2) {
                // The base grid (clustered at the segment ends, eq. A6), each interval halved until theta1..theta3
                // move by at most kMaxChord between its ends (the wrist curve turns fast near joint 1's and joint
                // 2's axes: a scale of the wrist's distance from them, however small); then each leaf interval is
                // searched for roots of g.
                Sample stack[kMaxDepth + 2][2];
                Sample prev = sample_at(m, w, u, sa, k, sg);
                for (int i = 1; i <= samples; ++i) {
                    const double t = 0.5 * (1.0 - std::cos(kPi * i / samples));
                    const Sample next = sample_at(m, w, u, i == samples ? sb : sa + (sb - sa) * t, k, sg);
                    int top = 0;
                    stack[0][0] = prev;
                    stack[0][1] = next;
                    int depth[kMaxDepth + 2];
                    depth[0] = 0;
                    while (top >= 0) {
                        const Sample x = stack[top][0], y = stack[top][1];
                        const int d = depth[top];
                        --top;
                        if (d < kMaxDepth && chord(x, y) > kMaxChord) {
                            const Sample mid_s = sample_at(m, w, u, 0.5 * (x.s + y.s), k, sg);
                            ++top;
                            stack[top][0] = mid_s;
                            stack[top][1] = y;
                            depth[top] = d + 1;
                            ++top;
                            stack[top][0] = x;
                            stack[top][1] = mid_s;
                            depth[top] = d + 1;
                            continue;
                        }
                        leaf(x, y, x.s == sa, y.s == sb);
                    }
                    prev = next;
                }
            }
        }
    }
    const int keep = std::min(std::min(found, kMaxAimSolutions), cap);
    for (int i = 0; i < keep; ++i) out[i] = roots[i];
    return found;
}

AimAnswer aim_short(const AimModel& am, const double* target, const double* direction, const double* reference,
                    const AimOptions& opt) noexcept {
    const ShortModel& m = am.m;
    AimAnswer ans;
    AimPose all[kMaxAimSolutions];
    const int found = std::min(aim_short_all(am, target, direction, am.ins_lo, am.ins_hi, opt.samples, all,
                                             kMaxAimSolutions), kMaxAimSolutions);
    const double* u = direction;
    int best = -1;
    double best_cost = std::numeric_limits<double>::infinity();
    AimPose chosen;
    int inside = 0;
    for (int i = 0; i < found; ++i) {
        AimPose p = all[i];
        if (!aim::detail::fit_joints(m.lower, m.upper, 4, p.q)) continue;
        double tip[3], axis[3];
        pose_tip(am, p, tip, axis);
        const double e = std::sqrt((tip[0] - target[0]) * (tip[0] - target[0]) +
                                   (tip[1] - target[1]) * (tip[1] - target[1]) +
                                   (tip[2] - target[2]) * (tip[2] - target[2]));
        if (!(e <= opt.tol_mm) || !(angle_between(axis, u) <= opt.tol_rad)) continue;
        ++inside;
        const double c = criterion_cost(am, p, reference, opt.criterion, opt);
        if (c < best_cost) {
            best_cost = c;
            best = i;
            chosen = p;
        }
    }
    if (best < 0 && !opt.nearest) {
        // asked not to look for the nearest pose: the reference (inside the limits), with its own errors
        for (int i = 0; i < 4; ++i) chosen.q[i] = reference[i];
        chosen.s = reference[4];
        clamp_pose(am, am.ins_lo, am.ins_hi, chosen);
    } else if (best < 0) {
        // No exact solution inside the limits: descend from the roots (clamped into the limits), from the
        // reference and from a small grid of poses that face the target (theta1 toward it and away, theta2 of
        // -1, 0, 1 rad, the rest straight, the stage at three values around the target's x), each for a few
        // steps; the best one is then descended to the end.
        AimPose starts[kDescentStarts + kGridStarts];
        int ns = 0;
        for (int i = 0; i < found && ns < kDescentStarts - 1; ++i) starts[ns++] = all[i];
        AimPose r;
        for (int i = 0; i < 4; ++i) r.q[i] = reference[i];
        r.s = reference[4];
        starts[ns++] = r;
        const double reach = m.scale;
        const double s_mid = clampd(target[0], am.ins_lo, am.ins_hi);
        const double s_vals[3] = {clampd(target[0] - 0.5 * reach, am.ins_lo, am.ins_hi), s_mid,
                                  clampd(target[0] + 0.5 * reach, am.ins_lo, am.ins_hi)};
        for (double sv : s_vals) {
            const double az = std::atan2(target[1], target[0] - sv);
            for (int flip = 0; flip < 2; ++flip) {
                for (int e = -1; e <= 1; ++e) {
                    AimPose g;
                    g.q[0] = wrap(az + flip * kPi - m.offset[0]);
                    g.q[1] = wrap(static_cast<double>(e) - m.offset[1]);
                    g.q[2] = wrap(-m.offset[2]);
                    g.q[3] = wrap(-m.offset[3]);
                    g.s = sv;
                    starts[ns++] = g;
                }
            }
        }
        double best_res = std::numeric_limits<double>::infinity();
        for (int i = 0; i < ns; ++i) {
            const AimPose p = descend(am, starts[i], target, u, am.ins_lo, am.ins_hi, true, kSeedSteps);
            double res[6];
            const double c = residual(am, p, target, u, res);
            if (c < best_res) {
                best_res = c;
                chosen = p;
            }
        }
        chosen = descend(am, chosen, target, u, am.ins_lo, am.ins_hi, true, kDescentSteps);
    }
    for (int i = 0; i < 4; ++i) ans.q[i] = chosen.q[i];
    ans.s = chosen.s;
    pose_tip(am, chosen, ans.tip, ans.axis);
    const double d[3] = {ans.tip[0] - target[0], ans.tip[1] - target[1], ans.tip[2] - target[2]};
    ans.error_mm = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    ans.error_rad = angle_between(ans.axis, u);
    ans.solutions = inside;
    ans.clearance_mm = min_clearance(am, chosen, opt);
    ans.status = (ans.error_mm <= opt.tol_mm && ans.error_rad <= opt.tol_rad) ? Status::Reached : Status::Unreachable;
    return ans;
}

void aim_short_batch(const AimModel& am, std::size_t count, const AimBatchIO& io, const AimOptions& opt,
                     std::size_t threads) {
    parallel_for(count, threads, [&](std::size_t i) {
        const double* ref = io.reference + (io.ref_rows == 1 ? 0 : i * 5);
        aim::detail::write_row(io, i, 4, aim_short(am, io.targets + 3 * i, io.directions + 3 * i, ref, opt));
    });
}

}  // namespace snakeik
