// The 2n-link exact solver (docs/long_modules.md), every criterion, samples and joint ranges, for one target.
// It was ported from the numpy solver kept as tests/oracle_long.py (the second formulation the tests compare
// it with); the names in the comments below (long._pull, long_tail._rank, long_chain.chain, ...) are that
// file's functions: the same candidates in the same order, the same ranking keys and thresholds, and the
// same order of floating-point operations as numpy 2.x with OpenBLAS runs them on x86-64 (einsum's summation
// orders, LAPACK getf2/getrs for the 3x3 solves, pairwise sums for the model's constants).  Measured before
// the port of the other criteria: with glibc's acos/atan2/hypot in numpy, criterion "closest" on full turns
// equals it bit for bit (374,000 targets: 6-12 links, four kinds of reference, random lengths, twist signs and
// offsets, typed twists); numpy's own AVX-512 arccos/arctan2/hypot differ from glibc's by one ulp in ~8 % of
// calls, which moves q by up to ~1e-6 rad near a fold of the tail (sqrt of an ulp) and in rare ties picks
// another exact member of the self-motion.
#include "snakeik/exact_long.hpp"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <new>
#include <vector>

#include "snakeik/batch.hpp"
#include "branch_inline.hpp"
#include "clearance_common.hpp"
#include "search_common.hpp"
#include "snakeik/exact_branch.hpp"

namespace snakeik {
namespace {

using exact::detail::wrap_angle;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kHalfPi = exact::kPi / 2;
// EXACT_CANDIDATE_MM: an exact tail / solution has tip error at most this, mm.
constexpr double kCand = exact::kExactCandidateMm;
// LENGTH_EPS_MM (snakeik.model.tolerances): lengths at most this count as zero.
constexpr double kLengthEps = 1e-12;
// long.py: MAX_STEP_RAD, CONVERGED_RAD, PULL_STEPS, POLISH_STEPS, _TOL_FLOOR_ULPS.
constexpr double kMaxStepRad = 0.5;
constexpr double kConvergedRad = 1e-10;
constexpr int kPullSteps = 2;
constexpr int kPolishSteps = 4;
constexpr double kTolFloorUlps = 32;
// long_model.py: TWIST_TOL_RAD, MAX_LENGTH_MM, _EQUAL_LENGTH_FRACTION, _FULL_TURN_SLACK_RAD.
constexpr double kTwistTolRad = 1e-4;
constexpr double kMaxLengthMm = 1e20;
constexpr double kEqualLengthFraction = 1e-9;
constexpr double kFullTurnSlackRad = 1e-12;
// long.py's _CLEARANCE_TIE_WEIGHT: mm of clearance per rad of joint distance to the reference in the tie-break.
constexpr double kClearanceTieWeight = 1e-6;
// Points of the R sequence over all joints that start those steps after the search's own configurations.
constexpr int kLimitsLmStarts = 8;
// long_tail.py: NEAR_OFFSETS_RAD, FAR_CANDIDATES.
constexpr double kNearOffset = 0.05;
constexpr int kFarCandidates = 4;
// ik.result.safe_norm: rows with a component above this are scaled first.
constexpr double kSafeNormAboveMm = 1e150;

constexpr int kMaxN = kMaxLongLinks;

// |v|, mm: sqrt(x^2 + y^2 + z^2), scaled by the largest component beyond 1e150 (ik.result.safe_norm).
double safe_norm3(double x, double y, double z) noexcept {
    const double big = exact::detail::fmax(std::fabs(x), exact::detail::fmax(std::fabs(y), std::fabs(z)));
    if (!(big > kSafeNormAboveMm)) return std::sqrt(x * x + y * y + z * z);
    const double u = x / big, v = y / big, w = z / big;
    return exact::detail::fmin(big * std::sqrt(u * u + v * v + w * w), std::numeric_limits<double>::max());
}

// numpy's sum of a contiguous float64 array of at most 128 values (8 accumulators from 8 values on), so
// the model's constants equal Python's to the last bit.
double np_sum(const double* v, int count) noexcept {
    if (count < 8) {
        double s = 0.0;
        for (int i = 0; i < count; ++i) s += v[i];
        return s;
    }
    // count <= kMaxLongLinks = 64: numpy's one block (it splits blocks of more than 128)
    double r[8];
    for (int j = 0; j < 8; ++j) r[j] = v[j];
    int i = 8;
    for (; i < count - count % 8; i += 8)
        for (int j = 0; j < 8; ++j) r[j] += v[i + j];
    double s = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < count; ++i) s += v[i];
    return s;
}

// ----------------------------------------------------------------------------- chain geometry (long_chain.py)
// The running frame of a chain walk: axes x, y, z and origin o (long_chain._step).
struct Frame {
    double X[3] = {1, 0, 0}, Y[3] = {0, 1, 0}, Z[3] = {0, 0, 1}, o[3] = {0, 0, 0};
};

// One link Rz(theta) Tx(a) Rx(alpha), in long_chain._step's order of operations.
inline void step(Frame& f, double theta, double a, double ca, double sa) noexcept {
    const double c = std::cos(theta), s = std::sin(theta);
    for (int r = 0; r < 3; ++r) {
        const double x = c * f.X[r] + s * f.Y[r];
        const double yp = c * f.Y[r] - s * f.X[r];
        const double y = ca * yp + sa * f.Z[r];
        const double z = ca * f.Z[r] - sa * yp;
        f.X[r] = x;
        f.Y[r] = y;
        f.Z[r] = z;
        f.o[r] = f.o[r] + a * x;
    }
}

// Joint origins pts ((n + 1) x 3) and axes z_0..z_{n-1} (n x 3) of DH angles theta (long_chain.chain);
// `actual`: the robot's own twists, else the nominal ones.
void chain(const LongModel& m, const double* theta, bool actual, double* pts, double* axes) noexcept {
    const double* ca = actual ? m.ca_actual : m.ca;
    const double* sa = actual ? m.sa_actual : m.sa;
    Frame f;
    pts[0] = pts[1] = pts[2] = 0.0;
    for (int i = 0; i < m.n; ++i) {
        for (int r = 0; r < 3; ++r) axes[3 * i + r] = f.Z[r];
        step(f, theta[i], m.a[i], ca[i], sa[i]);
        for (int r = 0; r < 3; ++r) pts[3 * (i + 1) + r] = f.o[r];
    }
}

// Tip of joint angles q (n): long._tip, mm.
void tip_of(const LongModel& m, const double* q, bool actual, double* tip) noexcept {
    double theta[kMaxN];
    for (int i = 0; i < m.n; ++i) theta[i] = q[i] + m.offset[i];
    const double* ca = actual ? m.ca_actual : m.ca;
    const double* sa = actual ? m.sa_actual : m.sa;
    Frame f;
    for (int i = 0; i < m.n; ++i) step(f, theta[i], m.a[i], ca[i], sa[i]);
    tip[0] = f.o[0];
    tip[1] = f.o[1];
    tip[2] = f.o[2];
}

// Position Jacobian (3 x n, row-major) from a chain walk: column i is z_i x (tip - o_i).
void jacobian_from_chain(const LongModel& m, const double* pts, const double* axes, double* J) noexcept {
    const int n = m.n;
    const double* tip = pts + 3 * n;
    for (int i = 0; i < n; ++i) {
        const double* z = axes + 3 * i;
        const double bx = tip[0] - pts[3 * i], by = tip[1] - pts[3 * i + 1], bz = tip[2] - pts[3 * i + 2];
        J[0 * n + i] = z[1] * bz - z[2] * by;
        J[1 * n + i] = z[2] * bx - z[0] * bz;
        J[2 * n + i] = z[0] * by - z[1] * bx;
    }
}

// Tip (3) and Jacobian (3 x n) at joint angles q (n).
void tip_jacobian(const LongModel& m, const double* q, bool actual, double* tip, double* J) noexcept {
    double theta[kMaxN] = {}, pts[3 * (kMaxN + 1)], axes[3 * kMaxN];
    for (int i = 0; i < m.n; ++i) theta[i] = q[i] + m.offset[i];
    chain(m, theta, actual, pts, axes);
    jacobian_from_chain(m, pts, axes, J);
    tip[0] = pts[3 * m.n];
    tip[1] = pts[3 * m.n + 1];
    tip[2] = pts[3 * m.n + 2];
}

// sum a_i b_i over `count` values, first to last: numpy's einsum on the Jacobian (a strided view, so the
// plain loop, not the two-lane kernel of contiguous operands), so that J J^T and J d equal Python's.
double dot(const double* a, const double* b, int count) noexcept {
    double s = 0.0;
    for (int i = 0; i < count; ++i) s = s + a[i] * b[i];
    return s;
}

// (J^T y)_c = sum_i J_ic y_i in the order of numpy's einsum here (the reduction axis is the Jacobian's
// contiguous one: the two-lane kernel, lane 0 = rows 0 and 2, lane 1 = row 1).
inline double jt_y(const double* J, int n, int c, const double* y) noexcept {
    return (J[c] * y[0] + J[2 * n + c] * y[2]) + J[n + c] * y[1];
}

// M = J W^-1 J^T + (1e-12 trace + 1e-300) I (3 x 3): the damped Gram matrix of long._pull/_refine/_polish
// (winv: the criterion's reciprocal weights, nullptr for ones; (J_i winv) J_j as numpy's einsum of J W^-1 and J).
void gram(const LongModel& m, const double* J, const double* winv, double M[3][3]) noexcept {
    const int n = m.n;
    if (winv == nullptr) {
        for (int i = 0; i < 3; ++i)
            for (int j = i; j < 3; ++j) M[i][j] = M[j][i] = dot(J + i * n, J + j * n, n);  // a b = b a exactly
    } else {
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
                double s = 0.0;
                for (int c = 0; c < n; ++c) s = s + (J[i * n + c] * winv[c]) * J[j * n + c];
                M[i][j] = s;
            }
    }
    const double lam = 1e-12 * (M[0][0] + M[1][1] + M[2][2]) + 1e-300;
    for (int i = 0; i < 3; ++i) M[i][i] += lam;
}

// x = M^-1 b for the damped Gram matrix (regular), in the order of operations of numpy's LAPACK
// (OpenBLAS getf2: left-looking LU with partial pivoting, multipliers scaled by the pivot's reciprocal;
// getrs: column-oriented triangular solves), so that the Newton and Gauss-Newton steps equal Python's.
void solve3(const double M[3][3], const double b_in[3], double x[3]) noexcept {
    double A[3][3], b[3] = {b_in[0], b_in[1], b_in[2]};
    int piv[3] = {0, 1, 2};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) A[i][j] = M[i][j];
    for (int j = 0; j < 3; ++j) {
        for (int i = 0; i < j; ++i) {  // the earlier row swaps, on column j
            const double t = A[i][j];
            A[i][j] = A[piv[i]][j];
            A[piv[i]][j] = t;
        }
        for (int i = 1; i < j; ++i) {  // unit lower triangular solve of the top of column j
            double t = 0.0;
            for (int c = 0; c < i; ++c) t = t + A[i][c] * A[c][j];
            A[i][j] -= t;
        }
        if (j > 0)
            for (int i = j; i < 3; ++i) {  // the rest of column j minus L U
                double t = 0.0;
                for (int c = 0; c < j; ++c) t = t + A[i][c] * A[c][j];
                A[i][j] = A[i][j] + -1.0 * t;
            }
        int jp = j;
        for (int i = j + 1; i < 3; ++i)
            if (std::fabs(A[i][j]) > std::fabs(A[jp][j])) jp = i;
        piv[j] = jp;
        if (A[jp][j] != 0.0) {
            const double inv = 1.0 / A[jp][j];
            if (jp != j)
                for (int c = 0; c <= j; ++c) {
                    const double t = A[j][c];
                    A[j][c] = A[jp][c];
                    A[jp][c] = t;
                }
            for (int i = j + 1; i < 3; ++i) A[i][j] *= inv;
        }
    }
    for (int i = 0; i < 3; ++i) {
        const double t = b[i];
        b[i] = b[piv[i]];
        b[piv[i]] = t;
    }
    for (int i = 0; i < 3; ++i)
        for (int r = i + 1; r < 3; ++r) b[r] = b[r] + (-b[i]) * A[r][i];
    for (int i = 2; i >= 0; --i) {
        b[i] /= A[i][i];
        for (int r = 0; r < i; ++r) b[r] = b[r] + (-b[i]) * A[r][i];
    }
    x[0] = b[0];
    x[1] = b[1];
    x[2] = b[2];
}

// The target p in the frame of the outer joints q_outer (k): R^T (p - o), mm (long._tail_local).
exact::Vec3 tail_local(const LongModel& m, const double* q_outer, const double* p) noexcept {
    Frame f;
    for (int i = 0; i < m.k; ++i) step(f, q_outer[i] + m.offset[i], m.a[i], m.ca[i], m.sa[i]);
    const double d0 = p[0] - f.o[0], d1 = p[1] - f.o[1], d2 = p[2] - f.o[2];
    exact::Vec3 w;
    w.x = f.X[0] * d0 + f.X[1] * d1 + f.X[2] * d2;
    w.y = f.Y[0] * d0 + f.Y[1] * d1 + f.Y[2] * d2;
    w.z = f.Z[0] * d0 + f.Z[1] * d1 + f.Z[2] * d2;
    return w;
}

// Signed distance of p to the workspace: hypot(r - a1, z) - sum(a[1:]), mm (long_chain.workspace_gap).
double workspace_gap(const LongModel& m, const double* p) noexcept {
    return std::hypot(std::hypot(p[0], p[1]) - m.a1, p[2]) - m.reach1;
}

// DH angles (n) of the planar anchor at theta1 (long_chain.anchor_theta).
void anchor_theta(const LongModel& m, const double* p, double t1, double* theta) noexcept {
    const double c1 = std::cos(t1), s1 = std::sin(t1);
    const double rho = p[0] * c1 + p[1] * s1;
    const double X = rho - m.a1;  // eq. 2 of docs/exact_solver.md: the target in frame 1
    const double Y = m.e1 * p[2];
    const double d = std::hypot(X, Y);
    const double g1 = m.glen[0], g2 = m.glen[1], g3 = m.glen[2];
    const double dc = exact::detail::fmin(d, g1 + g2 + g3);
    const double lo = exact::detail::fmax(std::fabs(g1 - g2), std::fabs(dc - g3));
    const double hi = exact::detail::fmin(g1 + g2, dc + g3);
    const double w = lo <= hi ? 0.5 * (lo + hi) : hi;  // |G1 + G2|: mid of its feasible range
    const double ang_t = d > kLengthEps ? std::atan2(Y, X) : 0.0;
    double den = 2.0 * w * dc;
    const double cb = den > kLengthEps * kLengthEps ? (w * w + dc * dc - g3 * g3) / den : 1.0;
    const double ang_w = ang_t + std::acos(exact::detail::fmin(1.0, exact::detail::fmax(-1.0, cb)));
    den = 2.0 * g1 * w;
    const double cg = den > kLengthEps * kLengthEps ? (g1 * g1 + w * w - g2 * g2) / den : 1.0;
    const double ang_1 = ang_w - std::acos(exact::detail::fmin(1.0, exact::detail::fmax(-1.0, cg)));
    const double wx = w * std::cos(ang_w), wy = w * std::sin(ang_w);
    double ang_2 = std::atan2(wy - g1 * std::sin(ang_1), wx - g1 * std::cos(ang_1));
    double ang_3 = std::atan2(dc * std::sin(ang_t) - wy, dc * std::cos(ang_t) - wx);
    if (g2 <= kLengthEps) ang_2 = ang_1;
    if (g3 <= kLengthEps) ang_3 = ang_2;
    const double groups[3] = {ang_1, ang_2, ang_3};
    for (int i = 0; i < m.n; ++i) theta[i] = 0.0;
    theta[0] = t1;
    double prev = 0.0;
    for (int j = 0; j < m.segments; ++j) {
        const double psi = groups[m.group[j]];
        theta[2 * j + 1] = m.sense[j] * (psi - prev);  // joint 2m turns segment m about sense_m z_1
        prev = psi;
    }
}

// ----------------------------------------------------------------------------- joint ranges
// long._to_joint: joint angles q (n) wrapped into [-pi, pi) (full turn) or moved into the limits (in place).
void to_joint(const LongModel& m, double* q) noexcept {
    for (int i = 0; i < m.n; ++i) {
        q[i] = wrap_angle(q[i]);
        if (!m.full_turn) q[i] = exact::detail::fit_into_range(q[i], m.lower[i], m.upper[i]);
    }
}

// Joint i's angle v clipped to its limits (np.clip).
inline double clip_joint(const LongModel& m, int i, double v) noexcept {
    return exact::detail::fmin(exact::detail::fmax(v, m.lower[i]), m.upper[i]);
}

// An angle moved into joint i's limits by whole turns, then clipped to them (long._clip_outer's rule).
inline double into_limits(const LongModel& m, int i, double v) noexcept {
    return clip_joint(m, i, exact::detail::fit_into_range(wrap_angle(v), m.lower[i], m.upper[i]));
}

// long._clip_outer: outer joints (k) wrapped (full turn), or moved into the limits and clipped to them.
void clip_outer(const LongModel& m, const double* in, double* out) noexcept {
    for (int i = 0; i < m.k; ++i) out[i] = m.full_turn ? wrap_angle(in[i]) : into_limits(m, i, in[i]);
}

// long._inside: q (n) within the joint limits to 1e-12 rad.
bool inside_limits(const LongModel& m, const double* q) noexcept {
    for (int i = 0; i < m.n; ++i)
        if (q[i] < m.lower[i] - 1e-12 || q[i] > m.upper[i] + 1e-12) return false;
    return true;
}

// ----------------------------------------------------------------------------- one target's constants
// What the search of one target reads: the model, the options, and the criterion's quadratic (long.parse_options:
// centre and weights; the reference moved into the limits).
struct Ctx {
    const LongModel& m;
    const LongOptions& o;
    double ref[kMaxN];     // the reference, rad (wrapped, or fitted into binding limits)
    double centre[kMaxN];  // the quadratic criterion's centre, rad
    double weight[kMaxN];  // its weights, and their reciprocals
    double winv[kMaxN];
    bool near_only;        // the tail's near candidates only (bounded work with binding limits)
    Ctx(const LongModel& model, const LongOptions& opt, const double* reference) noexcept
        : m(model), o(opt), near_only(opt.bounded && !model.full_turn) {
        for (int i = 0; i < m.n; ++i) {
            double r = 0.0;
            if (reference != nullptr) {
                r = wrap_angle(reference[i]);
                if (!m.full_turn) r = exact::detail::fit_into_range(r, m.lower[i], m.upper[i]);
            }
            ref[i] = r;
            centre[i] = r;
            weight[i] = winv[i] = 1.0;
            if (o.criterion == LongCriterion::Limits) {
                const double half = exact::detail::fmax(0.5 * (m.upper[i] - m.lower[i]), 1e-6);
                centre[i] = wrap_angle((m.lower[i] + m.upper[i]) / 2.0);
                weight[i] = 1.0 / (half * half);
                winv[i] = 1.0 / weight[i];
            } else if (o.criterion == LongCriterion::Bending) {
                centre[i] = wrap_angle(-m.offset[i]);  // DH angle 0: straight
            }
        }
    }
};

// The anchor in joint angles (long._anchor_rows): theta1 = phi, or the reference's on the axis.
void anchor_joints(const Ctx& c, const double* p, double* q) noexcept {
    const LongModel& m = c.m;
    const double r = std::hypot(p[0], p[1]);
    const double t1 = r > 1e-9 * exact::detail::fmax(m.scale, 1.0) ? std::atan2(p[1], p[0]) : c.ref[0] + m.offset[0];
    double theta[kMaxN];
    anchor_theta(m, p, t1, theta);
    for (int i = 0; i < m.n; ++i) q[i] = theta[i] - m.offset[i];
    to_joint(m, q);
}

// ----------------------------------------------------------------------------- the 4-link tail (long_tail.py)
bool point_feasible(double viol) noexcept { return viol == viol && viol <= kCand; }

// long._tail_feasible: the tail reaches w (screens, then the exact test of eq. 7; its limits aside).
bool tail_feasible(const LongModel& m, const exact::Vec3& w) noexcept {
    const double* a = m.tail.a;
    const double r = std::hypot(w.x, w.y);
    // the tail's planar family reaches [|a2 + a3 - a4|, a2 + a3 + a4] from joint 2's circle: sufficient;
    // that distance at most a2 + a3 + a4: necessary (docs/long_modules.md)
    const double lo = std::fabs(a[1] + a[2] - a[3]), hi = a[1] + a[2] + a[3];
    const double d_near = std::hypot(r - a[0], w.z);
    const double d_far = std::hypot(r + a[0], w.z);
    const double slack = 1e-9 * exact::detail::fmax(m.scale, 1.0);
    if ((d_near >= lo + slack && d_near <= hi - slack) || (d_far >= lo + slack && d_far <= hi - slack)) return true;
    if (!(d_near <= hi + slack)) return false;
    exact::FeasiblePoints fp;
    exact::feasible_points(m.tail, w.x, w.y, w.z, fp);  // long_tail.tail_reachable
    for (double v : fp.viol)
        if (point_feasible(v)) return true;
    return false;
}

struct TailPick {
    double q[4] = {};  // joint angles, wrapped (full turn) or inside the tail's limits
    double err = kInf;
};

// The branches of one theta1 candidate of the tail: roots and violations first, the angles when a ranking needs
// them (an exact branch, the tip-error re-ranking, a limits test, or the winner's tip); each evaluated once and
// shared by the rankings below.
struct TailCand {
    double t1 = 0;
    double t3_ref = 0;
    exact::detail::Eval4 e;
    bool angles = false;
    const exact::detail::Eval4& with_angles(const ShortModel& tm) noexcept {
        if (!angles) {
            exact::detail::eval4_angles(tm, &t3_ref, e);
            angles = true;
        }
        return e;
    }
};
inline void tail_cand(const ShortModel& tm, const exact::Vec3& w, double t3_ref, double t1, TailCand& out) noexcept {
    out.t1 = t1;
    out.t3_ref = t3_ref;
    out.angles = false;
    exact::detail::eval4_roots(tm, t1, w.x, w.y, w.z, out.e);
}
// The same double, bit for bit (t1 + 0.0 is not t1 where t1 = -0.0).
inline bool same_bits(double a, double b) noexcept { return std::memcmp(&a, &b, sizeof(double)) == 0; }

// long_tail._rank's joint angles of the tail's DH angles th (4): offsets removed, moved into the tail's limits
// unless every range is a full turn.
inline void tail_joints(const ShortModel& tm, const double* th, double* q) noexcept {
    for (int k = 0; k < 4; ++k) {
        q[k] = th[k] - tm.offset[k];
        if (!tm.full_turn) q[k] = exact::detail::fit_into_range(wrap_angle(q[k]), tm.lower[k], tm.upper[k]);
    }
}
inline bool tail_outside(const ShortModel& tm, const double* q) noexcept {
    for (int k = 0; k < 4; ++k)
        if (q[k] < tm.lower[k] - 1e-12 || q[k] > tm.upper[k] + 1e-12) return true;
    return false;
}

// long_tail._rank, candidate by candidate: the first branch with the smallest key (wrapped joint distance to
// ref among exact ones inside the tail's limits, else 1e6 + violation; inf outside binding limits).  The key
// of a branch that is not exact by violation does not depend on its angles (but for the limits test).
struct Ranking {
    double key = kInf;
    bool have = false;
    double vmin = kInf;       // the smallest violation seen (before the limits test: long_tail._select's redo)
    TailCand* best = nullptr;  // the winner's candidate (`held` where it was a transient sample)
    int j = 0;
    TailCand held;
};
void consider(const ShortModel& tm, const exact::Vec3& w, const double* ref, TailCand& tc, bool use_fk,
              bool transient, Ranking& r) noexcept {
    for (int j = 0; j < 4; ++j) {
        double v = tc.e.viol[j / 2];
        if (v != v) v = kInf;
        r.vmin = exact::detail::fmin(r.vmin, v);
        double th[4] = {}, q[4] = {};
        const bool need = use_fk || v <= kCand || tm.binding;
        if (need) {
            exact::detail::eval4_theta(tc.with_angles(tm), tc.t1, j, th);
            tail_joints(tm, th, q);
        }
        if (use_fk) {
            v = exact::detail::fk_error(tm, th, w.x, w.y, w.z);
            if (!std::isfinite(v)) v = kInf;
        }
        if (tm.binding && tail_outside(tm, q)) v = kInf;
        double key;
        if (v <= kCand) {
            double d[4];
            for (int k = 0; k < 4; ++k) {
                d[k] = q[k] - ref[k];
                d[k] = exact::detail::wrapped_for_square(d[k], d[k] / exact::kTwoPi);  // wrapped, squared below
            }
            // sum d^2 as numpy's einsum adds a contiguous axis of 4 (two lanes: joints 1, 3 and 2, 4)
            key = (d[0] * d[0] + d[2] * d[2]) + (d[1] * d[1] + d[3] * d[3]);
        } else {
            key = 1e6 + v;
        }
        if (!r.have || key < r.key) {  // argmin: the first smallest
            r.have = true;
            r.key = key;
            r.j = j;
            if (transient) {
                if (&tc != &r.held) r.held = tc;
                r.best = &r.held;
            } else {
                r.best = &tc;
            }
        }
    }
}

// The ranking's winner as joint angles and its true tip error (inf where every candidate left the limits).
TailPick winner(const ShortModel& tm, const exact::Vec3& w, Ranking& r) noexcept {
    double th[4] = {};
    if (r.best != nullptr) exact::detail::eval4_theta(r.best->with_angles(tm), r.best->t1, r.j, th);
    TailPick out;
    tail_joints(tm, th, out.q);
    if (tm.full_turn)
        for (double& v : out.q) v = wrap_angle(v);
    const double err = exact::detail::fk_error(tm, th, w.x, w.y, w.z);
    out.err = std::isfinite(err) && std::isfinite(r.key) ? err : kInf;
    return out;
}

// The theta1 candidates of one ranking: c[0..split), then `samples` evenly spaced values from t1f (each
// evaluated when its turn comes: long_tail.tail_far's order), then c[split..count).
struct CandList {
    TailCand* const* c;
    int count;
    int split;
    int samples;
    double t1f, t3_ref;
};
Ranking rank(const ShortModel& tm, const exact::Vec3& w, const double* ref, const CandList& l, bool use_fk) noexcept {
    Ranking r;
    for (int s = 0; s < l.split; ++s) consider(tm, w, ref, *l.c[s], use_fk, false, r);
    TailCand tmp;
    for (int j = 1; j <= l.samples; ++j) {
        TailCand& tc = (r.best == &r.held) ? tmp : r.held;  // never overwrite the held winner
        tail_cand(tm, w, l.t3_ref, l.t1f + (exact::kTwoPi * j) / (l.samples + 1), tc);
        consider(tm, w, ref, tc, use_fk, true, r);
    }
    for (int s = l.split; s < l.count; ++s) consider(tm, w, ref, *l.c[s], use_fk, false, r);
    return r;
}

// long_tail._select: rank by violation, re-rank by true tip errors where the choice misses.
TailPick select(const ShortModel& tm, const exact::Vec3& w, const double* ref, const CandList& l) noexcept {
    Ranking r = rank(tm, w, ref, l, false);
    TailPick q = winner(tm, w, r);
    if (!(q.err <= kCand) && r.vmin <= kCand) {
        Ranking f = rank(tm, w, ref, l, true);
        q = winner(tm, w, f);
    }
    return q;
}
TailPick select(const ShortModel& tm, const exact::Vec3& w, const double* ref, TailCand* const* c,
                int count) noexcept {
    return select(tm, w, ref, CandList{c, count, count, 0, 0.0, 0.0});
}

// long_tail.tail_far: near candidates, `samples` evenly spaced ones and the feasible-set points nearest the
// reference.  `known` (3): the candidates tail_select evaluated already (theta1_ref and theta1_ref -+ NEAR_OFFSET).
TailPick tail_far(const ShortModel& tm, const exact::Vec3& w, const double* ref, TailCand* known,
                  int samples) noexcept {
    exact::FeasiblePoints fp;
    exact::feasible_points(tm, w.x, w.y, w.z, fp);
    double pts[30], gap[30];
    const double t1f = ref[0] + tm.offset[0];
    const double t3_ref = ref[2] + tm.offset[2];
    for (int i = 0; i < 15; ++i) {
        const double ac = std::acos(exact::detail::fmin(1.0, exact::detail::fmax(-1.0, fp.c[i])));
        pts[i] = fp.phi + ac;
        pts[15 + i] = fp.phi - ac;
    }
    for (int i = 0; i < 30; ++i) gap[i] = point_feasible(fp.viol[i % 15]) ? std::fabs(wrap_angle(pts[i] - t1f)) : kInf;
    // the first kFarCandidates of a stable argsort of gap (no NaN here): the least (gap, index), kept sorted
    int order[kFarCandidates];
    int kept = 0;
    for (int i = 0; i < 30; ++i) {
        if (kept == kFarCandidates && !(gap[i] < gap[order[kFarCandidates - 1]])) continue;
        int j = kept < kFarCandidates ? kept++ : kFarCandidates - 1;
        while (j > 0 && gap[order[j - 1]] > gap[i]) {
            order[j] = order[j - 1];
            --j;
        }
        order[j] = i;
    }
    // candidates t1f + 0.0, t1f - NEAR, t1f + NEAR, then pts[order[0..3]]: each theta1 evaluated once (in slots
    // left uninitialized until used: most of the 31 are not)
    union Slot {
        TailCand c;
        Slot() noexcept {}
    };
    Slot slot[1 + 30];
    auto fresh = [&slot](int k) noexcept { return new (&slot[k].c) TailCand; };
    TailCand* cand[3 + kFarCandidates];
    const double t0 = t1f + 0.0;
    if (same_bits(t0, known[0].t1)) {
        cand[0] = &known[0];
    } else {
        cand[0] = fresh(0);
        tail_cand(tm, w, t3_ref, t0, *cand[0]);
    }
    cand[1] = &known[1];
    cand[2] = &known[2];
    TailCand* at_pt[30] = {};
    for (int i = 0; i < kFarCandidates; ++i) {
        const int k = order[i];
        at_pt[k] = fresh(1 + k);
        tail_cand(tm, w, t3_ref, pts[k], *at_pt[k]);
        cand[3 + i] = at_pt[k];
    }
    TailPick q = select(tm, w, ref, CandList{cand, 3 + kFarCandidates, 3, samples, t1f, t3_ref});
    if (!(q.err <= kCand)) {  // rounding at a tangent end point: the near candidates and every feasible-set point
        TailCand* all[33];
        for (int i = 0; i < 3; ++i) all[i] = cand[i];
        for (int i = 0; i < 30; ++i) {
            if (at_pt[i] == nullptr) {
                at_pt[i] = fresh(1 + i);
                tail_cand(tm, w, t3_ref, pts[i], *at_pt[i]);
            }
            all[3 + i] = at_pt[i];
        }
        q = select(tm, w, ref, all, 33);
    }
    return q;
}

// long_tail.tail_select: the reference's theta1, the offsets around it, then tail_far (unless `near_only`: the
// bounded work of a tracking loop with binding limits, LongOptions::bounded).
TailPick tail_select(const ShortModel& tm, const exact::Vec3& w, const double* ref, int samples,
                     bool near_only = false) noexcept {
    const double t1r = ref[0] + tm.offset[0];
    const double t3_ref = ref[2] + tm.offset[2];
    TailCand known[3];
    tail_cand(tm, w, t3_ref, t1r, known[0]);
    TailCand* c[2] = {&known[0], nullptr};
    TailPick q = select(tm, w, ref, c, 1);
    if (q.err <= kCand) return q;
    tail_cand(tm, w, t3_ref, t1r + -kNearOffset, known[1]);
    tail_cand(tm, w, t3_ref, t1r + kNearOffset, known[2]);
    c[0] = &known[1];
    c[1] = &known[2];
    q = select(tm, w, ref, c, 2);
    if (q.err <= kCand || near_only) return q;
    return tail_far(tm, w, ref, known, samples);
}

// long._solve_tail: the outer joints q_outer (k) with the tail nearest tail_ref solved at them, into q (n); the
// tail's tip error (mm) returned.
double solve_tail(const Ctx& c, const double* q_outer, const double* p, const double* tail_ref, double* q) noexcept {
    const LongModel& m = c.m;
    const TailPick t = tail_select(m.tail, tail_local(m, q_outer, p), tail_ref, c.o.samples, c.near_only);
    for (int i = 0; i < m.k; ++i) q[i] = q_outer[i];
    for (int r = 0; r < 4; ++r) q[m.k + r] = t.q[r];
    return t.err;
}

// Whether the tail reaches p with outer joints q_outer, then the exact tail into q and its error into err
// (long: fe, then _solve_tail, which maps p into the outer joints' frame as fe does: once here).
bool try_outer(const Ctx& c, const double* q_outer, const double* p, const double* tail_ref, double* q,
               double& err) noexcept {
    const LongModel& m = c.m;
    const exact::Vec3 w = tail_local(m, q_outer, p);
    if (!tail_feasible(m, w)) return false;
    const TailPick t = tail_select(m.tail, w, tail_ref, c.o.samples, c.near_only);
    if (!(t.err <= kCand)) return false;
    for (int i = 0; i < m.k; ++i) q[i] = q_outer[i];
    for (int r = 0; r < 4; ++r) q[m.k + r] = t.q[r];
    err = t.err;
    return true;
}

// ----------------------------------------------------------------------------- the criteria (long._cost)
// sum_i w_i wrap(q_i - x_i)^2 (weights: nullptr for ones).
double weighted_sq(const LongModel& m, const double* q, const double* x, const double* w) noexcept {
    double s = 0.0;
    for (int i = 0; i < m.n; ++i) {
        const double d = wrap_angle(q[i] - x[i]);
        s += w == nullptr ? d * d : (d * w[i]) * d;
    }
    return s;
}

// The smallest clearance of configuration q's capsules to the obstacles (redundancy.min_clearance, bound=True).
double clearance_of(const Ctx& c, const double* q) noexcept {
    const LongModel& m = c.m;
    double theta[kMaxN], pts[3 * (kMaxN + 1)], axes[3 * kMaxN];
    for (int i = 0; i < m.n; ++i) theta[i] = q[i] + m.offset[i];
    chain(m, theta, true, pts, axes);
    return snakeik::detail::obstacle_min_clearance(pts, m.n, c.o.centers, c.o.radii, c.o.spheres, c.o.link_radius,
                                                   c.o.meshes);
}

// The criterion's cost of q (long._cost).
double cost_of(const Ctx& c, const double* q) noexcept {
    switch (c.o.criterion) {
        case LongCriterion::Clearance:
            return -clearance_of(c, q) + kClearanceTieWeight * std::sqrt(weighted_sq(c.m, q, c.ref, nullptr));
        case LongCriterion::Limits:
            return weighted_sq(c.m, q, c.centre, c.weight) + 1e-9 * std::sqrt(weighted_sq(c.m, q, c.ref, nullptr));
        case LongCriterion::Bending:
            return weighted_sq(c.m, q, c.centre, c.weight);
        case LongCriterion::Closest:
        default:
            return weighted_sq(c.m, q, c.centre, nullptr);
    }
}

// ----------------------------------------------------------------------------- the search (long.py)
// long._pull: PULL_STEPS minimum-norm Newton steps from the centre; its outer joints with the tail re-solved
// near the moved tail, into q (and its error into err) where exact.
bool pull(const Ctx& c, const double* p, double* q, double& err) noexcept {
    const LongModel& m = c.m;
    const int n = m.n;
    double qp[kMaxN], J[3 * kMaxN], tip[3];
    for (int i = 0; i < n; ++i) qp[i] = c.centre[i];
    for (int it = 0; it < kPullSteps; ++it) {
        tip_jacobian(m, qp, false, tip, J);
        const double e[3] = {p[0] - tip[0], p[1] - tip[1], p[2] - tip[2]};
        double M[3][3], y[3];
        gram(m, J, nullptr, M);
        solve3(M, e, y);
        double dq[kMaxN], big = 0.0;
        for (int col = 0; col < n; ++col) {
            double v = jt_y(J, n, col, y);
            if (!std::isfinite(v)) v = 0.0;
            dq[col] = v;
            big = exact::detail::fmax(big, std::fabs(v));
        }
        const double f = exact::detail::fmin(1.0, kMaxStepRad / exact::detail::fmax(big, 1e-300));
        for (int col = 0; col < n; ++col) qp[col] = qp[col] + dq[col] * f;
    }
    double out[kMaxN];
    clip_outer(m, qp, out);
    return try_outer(c, out, p, qp + m.k, q, err);
}

// long._refine: projected Gauss-Newton steps on the quadratic criterion along the self-motion (in place),
// dq = -(I - W^-1 J^T (J W^-1 J^T)^-1 J) (q - centre); a step is kept where the criterion's cost drops.
void refine(const Ctx& c, const double* p, double* q, double cost) noexcept {
    const LongModel& m = c.m;
    const int n = m.n, k = m.k;
    double scale = 1.0;
    double step0[kMaxN], big = 0.0;  // the projected step at q (unscaled): q only moves on a win
    bool fresh = false;
    for (int it = 0; it < c.o.steps; ++it) {
        if (!(scale > 1e-3)) break;
        if (!fresh) {
            double J[3 * kMaxN], tip[3], d[kMaxN];
            tip_jacobian(m, q, false, tip, J);
            for (int i = 0; i < n; ++i) d[i] = wrap_angle(q[i] - c.centre[i]);
            double M[3][3], b[3], y[3];
            gram(m, J, c.winv, M);
            for (int r = 0; r < 3; ++r) b[r] = dot(J + r * n, d, n);
            solve3(M, b, y);
            big = 0.0;
            for (int col = 0; col < n; ++col) {
                step0[col] = -(d[col] - c.winv[col] * jt_y(J, n, col, y));
                big = exact::detail::fmax(big, std::fabs(step0[col]));
            }
            fresh = true;
        }
        if (!(big > kConvergedRad)) break;  // converged (NaN too)
        const double f = scale * exact::detail::fmin(1.0, kMaxStepRad / exact::detail::fmax(big, 1e-300));
        double dq[kMaxN], moved[kMaxN], outer[kMaxN], tref[4], qn[kMaxN];
        for (int col = 0; col < n; ++col) dq[col] = step0[col] * f;
        for (int i = 0; i < k; ++i) moved[i] = q[i] + dq[i];
        clip_outer(m, moved, outer);
        for (int r = 0; r < 4; ++r) tref[r] = q[k + r] + dq[k + r];
        bool win = false;
        double en = kInf;
        if (try_outer(c, outer, p, tref, qn, en)) {
            const double cn = cost_of(c, qn);
            if (cn < cost) {
                for (int i = 0; i < n; ++i) q[i] = qn[i];
                cost = cn;
                win = true;
                fresh = false;
            }
        }
        if (!win) scale *= 0.5;
    }
}

// The quasi-random point j >= 1 in [0, 1)^k of the limits search: the additive recurrence of the k-dimensional
// golden ratio g (g^(k+1) = g + 1), u_i = frac(0.5 + j g^-(i+1)) (Roberts' R sequence): deterministic, the
// same for every target, evenly spread in any number of joints.
void r_sequence(int k, int j, double* u) noexcept {
    double g = 2.0;
    for (int it = 0; it < 64; ++it) g = std::pow(1.0 + g, 1.0 / (k + 1));
    double a = 1.0;
    for (int i = 0; i < k; ++i) {
        a /= g;
        const double v = 0.5 + j * a;
        u[i] = v - std::floor(v);
    }
}

// A point j >= 1 of the R sequence in k joints spread over their ranges into out (an unbounded side: one whole
// turn from the bounded one).
void range_point(const LongModel& m, int k, int j, double* out) noexcept {
    double u[kMaxN];
    r_sequence(k, j, u);
    for (int i = 0; i < k; ++i) {
        double lo = m.lower[i], width = m.upper[i] - m.lower[i];
        if (!std::isfinite(width)) {
            lo = std::isfinite(lo) ? lo : (std::isfinite(m.upper[i]) ? m.upper[i] - exact::kTwoPi : -exact::kPi);
            width = exact::kTwoPi;
        }
        out[i] = lo + u[i] * width;
    }
}

// long._limited_search: binding limits, no exact candidate yet: the centre's outer joints (the tail solved
// even where the test of eq. 7 fails: its nearest point inside its limits), then kLongLimitedSamples
// quasi-random outer joints inside the limits; the nearest configuration inside the limits kept (in place).
void limited_search(const Ctx& c, const double* p, double* q, double& err, bool& ok) noexcept {
    const LongModel& m = c.m;
    const int k = m.k;
    const double* tail_ref = c.centre + k;
    for (int j = 0; j <= kLongLimitedSamples && !ok; ++j) {
        double out[kMaxN], qc[kMaxN];
        double ec;
        if (j == 0) {
            clip_outer(m, c.centre, out);
            ec = solve_tail(c, out, p, tail_ref, qc);
        } else {
            range_point(m, k, j, out);
            if (!tail_feasible(m, tail_local(m, out, p))) continue;
            ec = solve_tail(c, out, p, tail_ref, qc);
        }
        if (ec < err && inside_limits(m, qc)) {
            for (int i = 0; i < m.n; ++i) q[i] = qc[i];
            err = ec;
        }
        ok = err <= kCand;
    }
}

// The nearest point inside binding limits from start q (in place): kLimitsLmSteps projected Levenberg-Marquardt
// steps on |fk(q) - p| over the box, each the damped minimum-norm step dq = J_F^T (J_F J_F^T + lam tr/3 I)^-1 e
// of the joints F not held (a joint at a limit that the step would carry through it is held there), on the
// robot's own twists; an increase of the error rejects the step and raises the damping.  Returns the tip error, mm.
double limits_lm(const LongModel& m, const double* p, double* q) noexcept {
    const int n = m.n;
    double J[3 * kMaxN], tip[3];
    tip_jacobian(m, q, true, tip, J);
    double e[3] = {p[0] - tip[0], p[1] - tip[1], p[2] - tip[2]};
    double f = safe_norm3(e[0], e[1], e[2]);
    double lam = 1e-3;
    for (int it = 0; it < kLimitsLmSteps && f > 0.1 * kCand; ++it) {
        bool held[kMaxN] = {};
        double dq[kMaxN] = {};
        for (int pass = 0; pass < 3; ++pass) {  // free the step, hold the joints it pushes through a limit
            double M[3][3] = {};
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j) {
                    double sum = 0.0;
                    for (int col = 0; col < n; ++col)
                        if (!held[col]) sum += J[i * n + col] * J[j * n + col];
                    M[i][j] = sum;
                }
            const double damp = lam * (M[0][0] + M[1][1] + M[2][2]) / 3.0 + 1e-300;
            for (int i = 0; i < 3; ++i) M[i][i] += damp;
            double y[3];
            solve3(M, e, y);
            bool more = false;
            for (int col = 0; col < n; ++col) {
                dq[col] = held[col] ? 0.0 : jt_y(J, n, col, y);
                const double v = q[col] + dq[col];
                // a joint at (within 1e-6 rad of) a limit that the step carries through it; one farther inside
                // is clipped to the limit below and held from the next step on
                if (!held[col] && ((v < m.lower[col] && q[col] <= m.lower[col] + 1e-6) ||
                                   (v > m.upper[col] && q[col] >= m.upper[col] - 1e-6))) {
                    held[col] = true;
                    more = true;
                }
            }
            if (!more) break;
        }
        double qn[kMaxN], Jn[3 * kMaxN], tn[3];
        for (int col = 0; col < n; ++col)
            qn[col] = clip_joint(m, col, q[col] + dq[col]);
        tip_jacobian(m, qn, true, tn, Jn);
        const double en[3] = {p[0] - tn[0], p[1] - tn[1], p[2] - tn[2]};
        const double fn = safe_norm3(en[0], en[1], en[2]);
        if (fn < f) {
            const bool stalled = f - fn <= 1e-12 * f + 1e-15;  // the nearest point inside the limits: converged
            for (int col = 0; col < n; ++col) q[col] = qn[col];
            for (int k = 0; k < 3 * n; ++k) J[k] = Jn[k];
            for (int r = 0; r < 3; ++r) e[r] = en[r];
            f = fn;
            lam = exact::detail::fmax(lam * 0.3, 1e-12);
            if (stalled) break;
        } else {
            if (lam >= 1e8) break;  // no descent at the largest damping: a stationary point
            lam = exact::detail::fmin(lam * 10.0, 1e8);
        }
    }
    return f;
}

// Binding limits, still no exact solution: limits_lm from the nearest configuration found (q, when inside the
// limits), the anchor, the centre, the middle of the ranges and kLimitsLmStarts points of the R sequence over
// all joints, each moved into the limits, until one is exact; the nearest kept in q.
void nearest_inside_limits(const Ctx& c, const double* p, double* q, double& err, bool& ok) noexcept {
    const LongModel& m = c.m;
    const int n = m.n;
    bool have = inside_limits(m, q);  // q holds a configuration inside the limits
    for (int s = have ? 0 : 1; s < 4 + kLimitsLmStarts && !ok; ++s) {
        double x[kMaxN];
        if (s == 0) {
            for (int i = 0; i < n; ++i) x[i] = q[i];
        } else if (s == 1) {
            anchor_joints(c, p, x);
        } else if (s == 2) {
            for (int i = 0; i < n; ++i) x[i] = c.centre[i];
        } else if (s == 3) {
            for (int i = 0; i < n; ++i)
                x[i] = std::isfinite(m.upper[i] - m.lower[i]) ? 0.5 * (m.lower[i] + m.upper[i]) : 0.0;
        } else {
            range_point(m, n, s - 3, x);
        }
        for (int i = 0; i < n; ++i) x[i] = into_limits(m, i, x[i]);
        const double e = limits_lm(m, p, x);
        if (!have || e < err) {
            for (int i = 0; i < n; ++i) q[i] = x[i];
            err = e;
            have = true;
        }
        ok = err <= kCand;
    }
}

// LongOptions::bounded: limits_lm from the reference clipped to the limits, into x (n); its tip error, mm.
double lm_from_reference(const Ctx& c, const double* p, double* x) noexcept {
    for (int i = 0; i < c.m.n; ++i) x[i] = clip_joint(c.m, i, c.ref[i]);
    return limits_lm(c.m, p, x);
}

// A small deterministic generator of the clearance search's perturbations (SplitMix64; normal deviates by
// Box-Muller's cosine branch): the same sequence for every target and platform.
struct SplitMix {
    std::uint64_t s;
    double uniform() noexcept {  // in [0, 1), 53 bits
        std::uint64_t z = (s += 0x9E3779B97F4A7C15ULL);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
        z ^= z >> 31;
        return static_cast<double>(z >> 11) * 0x1.0p-53;
    }
    double normal() noexcept {
        const double u1 = 1.0 - uniform(), u2 = uniform();  // u1 in (0, 1]
        return std::sqrt(-2.0 * std::log(u1)) * std::cos(exact::kTwoPi * u2);
    }
};
inline constexpr std::uint64_t kClearanceSeed = 0x5EED0CEA2A5CEULL;

// long._clearance_search: kLongClearanceSamples perturbations of the best outer joints (normal, 0.25 rad for
// the first half, 0.75 rad after), the tail re-solved near the best tail; a better exact one replaces it.
void clearance_search(const Ctx& c, const double* p, double* q, double& cost) noexcept {
    const LongModel& m = c.m;
    const int k = m.k;
    SplitMix rng{kClearanceSeed};
    for (int j = 0; j < kLongClearanceSamples; ++j) {
        const double amp = j < kLongClearanceSamples / 2 ? 0.25 : 0.75;
        double moved[kMaxN], out[kMaxN], tref[4], qc[kMaxN];
        for (int i = 0; i < k; ++i) moved[i] = q[i] + rng.normal() * amp;
        clip_outer(m, moved, out);
        for (int r = 0; r < 4; ++r) tref[r] = q[k + r];
        if (!(solve_tail(c, out, p, tref, qc) <= kCand)) continue;
        const double cc = cost_of(c, qc);
        if (cc < cost) {
            for (int i = 0; i < m.n; ++i) q[i] = qc[i];
            cost = cc;
        }
    }
}

// long._solve_inside for one target inside (or on) the workspace: configuration into q (joint angles).
void solve_inside(const Ctx& c, const double* p, double* q) noexcept {
    const LongModel& m = c.m;
    const int n = m.n, k = m.k;
    double q_out0[kMaxN];
    clip_outer(m, c.centre, q_out0);
    const double* tail_ref = c.centre + k;
    for (int i = 0; i < k; ++i) q[i] = q_out0[i];
    for (int r = 0; r < 4; ++r) q[k + r] = tail_ref[r];
    double err = kInf;
    const bool bounded = c.o.bounded && !m.full_turn;
    bool ok = pull(c, p, q, err);  // first start: the Newton steps from the centre
    if (!ok && !bounded) ok = try_outer(c, q_out0, p, tail_ref, q, err);  // second: the centre's outer joints
    if (!ok && bounded) {  // a tracking loop's bounded work: the steps from the reference
        err = lm_from_reference(c, p, q);
        ok = err <= kCand;
    } else if (!ok) {
        // the segment towards the planar anchor, the anchor itself last (exact inside the workspace)
        double anchor[kMaxN], delta[kMaxN], moved[kMaxN], out[kMaxN];
        anchor_joints(c, p, anchor);
        for (int i = 0; i < k; ++i) delta[i] = wrap_angle(anchor[i] - q_out0[i]);
        for (int j = 1; j < kLongSegmentPoints && !ok; ++j) {
            const double t = static_cast<double>(j) / kLongSegmentPoints;
            for (int i = 0; i < k; ++i) moved[i] = q_out0[i] + t * delta[i];
            clip_outer(m, moved, out);
            ok = try_outer(c, out, p, tail_ref, q, err);
        }
        if (!ok) {
            double tip[3];
            tip_of(m, anchor, false, tip);
            const double ea = safe_norm3(tip[0] - p[0], tip[1] - p[1], tip[2] - p[2]);
            if (ea < err && inside_limits(m, anchor)) {  // never a configuration outside the limits
                for (int i = 0; i < n; ++i) q[i] = anchor[i];
                err = ea;
            }
            ok = err <= kCand;
        }
        if (!ok && !m.full_turn) {
            limited_search(c, p, q, err, ok);
            if (!ok) nearest_inside_limits(c, p, q, err, ok);
        }
    }
    double cost = cost_of(c, q);
    if (c.o.criterion == LongCriterion::Clearance) clearance_search(c, p, q, cost);
    if (ok && c.o.steps > 0) refine(c, p, q, cost);
    to_joint(m, q);
}

// long._polish: Newton steps q += J^T (J J^T)^-1 (p - fk(q)) on the robot's own twists (in place).
void polish(const LongModel& m, const double* p, double* q) noexcept {
    const int n = m.n;
    for (int it = 0; it < kPolishSteps; ++it) {
        double J[3 * kMaxN], tip[3];
        tip_jacobian(m, q, true, tip, J);
        const double e[3] = {p[0] - tip[0], p[1] - tip[1], p[2] - tip[2]};
        if (!(e[0] * e[0] + e[1] * e[1] + e[2] * e[2] > kCand * kCand)) break;
        double M[3][3], y[3];
        gram(m, J, nullptr, M);
        solve3(M, e, y);
        for (int col = 0; col < n; ++col) q[col] = q[col] + (jt_y(J, n, col, y));
    }
}

double tip_error(const LongModel& m, const double* q, const double* p, double* tip) noexcept {
    tip_of(m, q, true, tip);
    return safe_norm3(tip[0] - p[0], tip[1] - p[1], tip[2] - p[2]);
}

}  // namespace

bool make_long_model(const Chain& chain, LongModel& out) noexcept {
    const std::size_t nn = chain.n();
    if (nn < 6 || nn % 2 != 0 || nn > static_cast<std::size_t>(kMaxLongLinks)) return false;
    if (chain.alpha.size() != nn || chain.d.size() != nn || chain.theta_offset.size() != nn ||
        chain.lower.size() != nn || chain.upper.size() != nn)
        return false;
    const int n = static_cast<int>(nn);
    struct Columns {  // the chain's columns as fixed arrays
        double a[kMaxLongLinks], alpha[kMaxLongLinks], d[kMaxLongLinks], theta_offset[kMaxLongLinks];
        double lower[kMaxLongLinks], upper[kMaxLongLinks];
    } c;
    for (std::size_t i = 0; i < nn; ++i) {
        c.a[i] = chain.a[i];
        c.alpha[i] = chain.alpha[i];
        c.d[i] = chain.d[i];
        c.theta_offset[i] = chain.theta_offset[i];
        c.lower[i] = chain.lower[i];
        c.upper[i] = chain.upper[i];
    }
    // long_model.long_unsupported_reason, in its order
    for (int i = 0; i < n; ++i)
        if (!(std::fabs(c.d[i]) <= kLengthEps)) return false;
    for (int i = 0; i < n - 1; ++i)
        if (!(std::fabs(std::fabs(c.alpha[i]) - kHalfPi) <= kTwistTolRad)) return false;
    double amin = kInf, amax = -kInf;
    for (int i = 0; i < n; ++i) {
        if (!std::isfinite(c.a[i]) || !std::isfinite(c.alpha[i]) || !std::isfinite(c.theta_offset[i])) return false;
        amin = exact::detail::fmin(amin, c.a[i]);
        amax = exact::detail::fmax(amax, c.a[i]);
    }
    if (amin < 0 || amax > kMaxLengthMm) return false;
    if (c.a[n - 3] <= kLengthEps || c.a[n - 1] <= kLengthEps) return false;
    if (std::fabs(c.a[n - 3] - c.a[n - 2]) <= kEqualLengthFraction * (c.a[n - 3] + c.a[n - 2])) return false;
    const int segs = n / 2;
    double seg[kMaxLongLinks / 2];
    for (int j = 1; j < segs; ++j) seg[j - 1] = c.a[2 * j - 1] + c.a[2 * j];
    seg[segs - 1] = c.a[n - 1];
    double smax = 0.0;
    for (int j = 0; j < segs; ++j) smax = exact::detail::fmax(smax, seg[j]);
    const double ssum = np_sum(seg, segs);
    if (2.0 * smax > ssum * (1.0 + 1e-12)) return false;

    LongModel m;
    m.n = n;
    m.k = n - 4;
    m.segments = segs;
    bool typed = false, full = true;
    double e[kMaxLongLinks];
    for (int i = 0; i < n; ++i) {
        m.a[i] = c.a[i];
        m.alpha_actual[i] = c.alpha[i];
        m.alpha[i] = i < n - 1 ? (std::sin(c.alpha[i]) > 0 ? kHalfPi : -kHalfPi) : c.alpha[i];
        if (m.alpha[i] != m.alpha_actual[i]) typed = true;
        e[i] = std::sin(m.alpha[i]) > 0 ? 1.0 : -1.0;
        m.ca[i] = std::cos(m.alpha[i]);
        m.sa[i] = std::sin(m.alpha[i]);
        m.ca_actual[i] = std::cos(m.alpha_actual[i]);
        m.sa_actual[i] = std::sin(m.alpha_actual[i]);
        m.offset[i] = c.theta_offset[i];
        m.lower[i] = c.lower[i];
        m.upper[i] = c.upper[i];
        if (!(c.lower[i] <= -exact::kPi + kFullTurnSlackRad && c.upper[i] >= exact::kPi - kFullTurnSlackRad))
            full = false;
    }
    m.typed = typed;
    m.full_turn = full;
    // joint 2m turns segment m about z_{2m-1} = sense_m z_1: with theta_{2m+1} = 0,
    // z_{2m+1} = -e_{2m} e_{2m+1} z_{2m-1} (docs/long_modules.md)
    m.sense[0] = 1.0;
    for (int j = 1; j < segs; ++j) m.sense[j] = m.sense[j - 1] * (-e[2 * j - 1] * e[2 * j]);
    for (int j = 0; j < segs; ++j) m.seg[j] = seg[j];
    // long_model._partition: the longest prefix with sum <= S/2, the next segment alone, the rest
    const double half = 0.5 * ssum;
    double acc = 0.0;
    int i = 0;
    while (i < segs && acc + seg[i] <= half * (1.0 + 1e-12)) {
        acc += seg[i];
        ++i;
    }
    for (int j = 0; j < segs; ++j) m.group[j] = j < i ? 0 : (j == i ? 1 : 2);
    for (int g = 0; g < 3; ++g) {
        double part[kMaxLongLinks / 2];
        int cnt = 0;
        for (int j = 0; j < segs; ++j)
            if (m.group[j] == g) part[cnt++] = seg[j];
        m.glen[g] = np_sum(part, cnt);
    }
    m.e1 = e[0];
    m.a1 = c.a[0];
    double absa[kMaxLongLinks];
    for (int j = 0; j < n; ++j) absa[j] = std::fabs(c.a[j]);
    m.reach1 = np_sum(c.a + 1, n - 1);
    const double scale = np_sum(absa, n);
    m.scale = scale;
    m.tol_floor_mm = kTolFloorUlps * std::ldexp(1.0, -52) * exact::detail::fmax(scale, 1.0);
    // the tail as a 4-link chain of the nominal twists, its own offsets and limits
    Chain tail;
    tail.a.assign(c.a + n - 4, c.a + n);
    tail.alpha.assign(m.alpha + n - 4, m.alpha + n);
    tail.d.assign(4, 0.0);
    tail.theta_offset.assign(c.theta_offset + n - 4, c.theta_offset + n);
    tail.lower.assign(c.lower + n - 4, c.lower + n);
    tail.upper.assign(c.upper + n - 4, c.upper + n);
    if (!make_short_model(tail, m.tail)) return false;
    out = m;
    return true;
}


LongAnswer solve_long(const LongModel& m, const double* target, const double* reference, const LongOptions& opt,
                      double* q_out) noexcept {
    const int n = m.n;
    LongAnswer ans;
    const double p[3] = {target[0], target[1], target[2]};
    ans.workspace_gap_mm = workspace_gap(m, p);
    LongOptions o = opt;
    o.steps = o.steps < 0 ? 0 : (o.steps > 1000 ? 1000 : o.steps);
    o.samples = o.samples < 0 ? 0 : (o.samples > kMaxLongSamples ? kMaxLongSamples : o.samples);
    const double tol = exact::detail::fmax(o.tol_mm, m.tol_floor_mm);
    const Ctx c(m, o, reference);
    double* q = q_out;
    double tip[3];
    if (ans.workspace_gap_mm > tol) {
        anchor_joints(c, p, q);  // the straight pose aimed at the target: the nearest workspace point (full turn)
        if (!m.full_turn && o.bounded) {
            // binding limits, bounded work: the steps from the reference towards the target itself
            double x[kMaxN];
            const double ex = lm_from_reference(c, p, x);
            const double ea = inside_limits(m, q) ? tip_error(m, q, p, tip) : kInf;
            if (!(ea < ex))
                for (int i = 0; i < n; ++i) q[i] = x[i];
        } else if (!m.full_turn) {
            // binding limits: the search for the boundary point on the target's ray from joint 2's circle too,
            // the nearer of the two to the target kept (long._solve_rows)
            const double t1 = std::atan2(p[1], p[0]);
            const double o1[3] = {m.a1 * std::cos(t1), m.a1 * std::sin(t1), 0.0};
            const double dx = p[0] - o1[0], dy = p[1] - o1[1], dz = p[2] - o1[2];
            const double len = exact::detail::fmax(safe_norm3(dx, dy, dz), 1e-300);
            const double reach = m.reach1 - 1e-9 * exact::detail::fmax(m.scale, 1.0);
            const double proxy[3] = {o1[0] + reach * (dx / len), o1[1] + reach * (dy / len),
                                     o1[2] + reach * (dz / len)};
            double qs[kMaxN];
            solve_inside(c, proxy, qs);
            const double es = tip_error(m, qs, p, tip);
            const double ea = inside_limits(m, q) ? tip_error(m, q, p, tip) : kInf;
            if (!(ea < es))
                for (int i = 0; i < n; ++i) q[i] = qs[i];
        }
    } else {
        solve_inside(c, p, q);
    }
    // a configuration the search never moved inside binding limits (no candidate inside them was found)
    // clipped to them: the answer is always inside the limits
    if (!m.full_turn && !inside_limits(m, q))
        for (int i = 0; i < n; ++i) q[i] = clip_joint(m, i, q[i]);
    // long._result: the forward chain on the robot's own twists, Newton polish where a reachable row misses
    double err = tip_error(m, q, p, tip);
    if (err > kCand && ans.workspace_gap_mm <= tol) {
        double qb[kMaxN], tb[3];
        for (int i = 0; i < n; ++i) qb[i] = q[i];
        polish(m, p, qb);
        double eb = tip_error(m, qb, p, tb);
        to_joint(m, qb);
        if (!m.full_turn && !(eb < err && inside_limits(m, qb))) {
            // binding limits: the Newton steps left them (a joint the search put at its limit); the projected
            // steps instead, which hold such a joint there and move the others
            for (int i = 0; i < n; ++i) qb[i] = q[i];
            eb = limits_lm(m, p, qb);
        }
        if (eb < err && inside_limits(m, qb)) {
            for (int i = 0; i < n; ++i) q[i] = qb[i];
            ans.polished = true;
            err = tip_error(m, q, p, tip);
        }
    }
    for (int r = 0; r < 3; ++r) ans.tip[r] = tip[r];
    ans.error_mm = err;
    ans.status = err <= tol ? Status::Reached : Status::Unreachable;
    return ans;
}

void solve_long_batch(const LongModel& m, std::size_t count, const BatchIO& io, const LongOptions& opt,
                      std::size_t threads, double* gap_mm, std::uint8_t* polished) {
    const auto n = static_cast<std::size_t>(m.n);
    parallel_for(count, threads, [&](std::size_t i) {
        const double* ref = io.reference == nullptr ? nullptr : io.reference + (io.ref_rows == 1 ? 0 : i * n);
        const LongAnswer ans = solve_long(m, io.targets + 3 * i, ref, opt, io.q + i * n);
        for (std::size_t r = 0; r < 3; ++r) io.tip[3 * i + r] = ans.tip[r];
        io.error_mm[i] = ans.error_mm;
        io.status[i] = static_cast<std::int8_t>(ans.status);
        if (gap_mm != nullptr) gap_mm[i] = ans.workspace_gap_mm;
        if (polished != nullptr) polished[i] = ans.polished ? 1 : 0;
    });
}

}  // namespace snakeik
