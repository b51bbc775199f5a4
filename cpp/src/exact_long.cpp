// The 2n-link exact solver, criterion "closest" (docs/long_modules.md): Python's snakeik.ik.exact.long
// (solve_long, batch path), long_model, long_chain and long_tail for one target: the same candidates in the
// same order, the same ranking keys and thresholds, and the same order of floating-point operations as
// numpy 2.x with OpenBLAS runs them on x86-64 (einsum's summation orders, LAPACK getf2/getrs for the 3x3
// solves, pairwise sums for the model's constants).  Measured: with glibc's acos/atan2/hypot in numpy the
// answers are equal bit for bit (374,000 targets: 6-12 links, four kinds of reference, random lengths,
// twist signs and offsets, typed twists); numpy's own AVX-512 arccos/arctan2/hypot differ from glibc's by
// one ulp in ~8 % of calls, which moves q by up to ~1e-6 rad near a fold of the tail (sqrt of an ulp) and
// in rare ties picks another exact member of the self-motion.
#include "snakeik/exact_long.hpp"

#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <new>
#include <vector>

#include "snakeik/batch.hpp"
#include "branch_inline.hpp"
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
// long.py: SEGMENT_POINTS, MAX_STEP_RAD, CONVERGED_RAD, PULL_STEPS, POLISH_STEPS, _TOL_FLOOR_ULPS.
constexpr int kSegmentPoints = 8;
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
    double theta[kMaxN], pts[3 * (kMaxN + 1)], axes[3 * kMaxN];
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

// M = J J^T + (1e-12 trace + 1e-300) I (3 x 3): the damped Gram matrix of long._pull/_refine/_polish.
void gram(const LongModel& m, const double* J, double M[3][3]) noexcept {
    const int n = m.n;
    for (int i = 0; i < 3; ++i)
        for (int j = i; j < 3; ++j) M[i][j] = M[j][i] = dot(J + i * n, J + j * n, n);  // a b = b a exactly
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

// The anchor in joint angles (long._anchor_rows): theta1 = phi, or the reference's on the axis.
void anchor_joints(const LongModel& m, const double* p, const double* ref, double* q) noexcept {
    const double r = std::hypot(p[0], p[1]);
    const double t1 = r > 1e-9 * exact::detail::fmax(m.scale, 1.0) ? std::atan2(p[1], p[0]) : ref[0] + m.offset[0];
    double theta[kMaxN];
    anchor_theta(m, p, t1, theta);
    for (int i = 0; i < m.n; ++i) q[i] = wrap_angle(theta[i] - m.offset[i]);
}

// ----------------------------------------------------------------------------- the 4-link tail (long_tail.py)
bool point_feasible(double viol) noexcept { return viol == viol && viol <= kCand; }

// long._tail_feasible: the tail reaches w (screens, then the exact test of eq. 7).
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
    double q[4] = {};  // joint angles, wrapped
    double err = kInf;
};

// The branches of one theta1 candidate of the tail: roots and violations first, the angles when a ranking needs
// them (an exact branch, the tip-error re-ranking, or the winner's tip); each evaluated once and shared by the
// rankings below.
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

// long_tail._rank over the branches of the theta1 candidates c[0..count): the first candidate with the
// smallest key (wrapped joint distance to ref among exact ones, else 1e6 + violation).  The key of a branch
// that is not exact by violation does not depend on its angles.
TailPick rank(const ShortModel& tm, const exact::Vec3& w, const double* ref, TailCand* const* c, int count,
              bool use_fk, double& vmin) noexcept {
    double best_key = kInf, best_th[4] = {};
    int best_s = -1, best_j = 0;
    bool have = false;
    vmin = kInf;
    for (int s = 0; s < count; ++s) {
        TailCand& tc = *c[s];
        for (int j = 0; j < 4; ++j) {
            double v = tc.e.viol[j / 2];
            if (v != v) v = kInf;
            double th[4] = {};
            const bool need = use_fk || v <= kCand;
            if (need) exact::detail::eval4_theta(tc.with_angles(tm), tc.t1, j, th);
            if (use_fk) {
                v = exact::detail::fk_error(tm, th, w.x, w.y, w.z);
                if (!std::isfinite(v)) v = kInf;
            }
            vmin = exact::detail::fmin(vmin, v);
            double key;
            if (v <= kCand) {
                double d[4];
                for (int k = 0; k < 4; ++k) {
                    d[k] = (th[k] - tm.offset[k]) - ref[k];
                    d[k] = exact::detail::wrapped_for_square(d[k], d[k] / exact::kTwoPi);  // wrapped, squared below
                }
                // sum d^2 as numpy's einsum adds a contiguous axis of 4 (two lanes: joints 1, 3 and 2, 4)
                key = (d[0] * d[0] + d[2] * d[2]) + (d[1] * d[1] + d[3] * d[3]);
            } else {
                key = 1e6 + v;
            }
            if (!have || key < best_key) {  // argmin: the first smallest
                have = true;
                best_key = key;
                best_s = s;
                best_j = j;
            }
        }
    }
    if (best_s >= 0) exact::detail::eval4_theta(c[best_s]->with_angles(tm), c[best_s]->t1, best_j, best_th);
    TailPick out;
    for (int k = 0; k < 4; ++k) out.q[k] = wrap_angle(best_th[k] - tm.offset[k]);
    const double err = exact::detail::fk_error(tm, best_th, w.x, w.y, w.z);
    out.err = std::isfinite(err) && std::isfinite(best_key) ? err : kInf;
    return out;
}

// long_tail._select: rank by violation, re-rank by true tip errors where the choice misses.
TailPick select(const ShortModel& tm, const exact::Vec3& w, const double* ref, TailCand* const* c,
                int count) noexcept {
    double vmin = kInf, unused = kInf;
    TailPick q = rank(tm, w, ref, c, count, false, vmin);
    if (!(q.err <= kCand) && vmin <= kCand) q = rank(tm, w, ref, c, count, true, unused);
    return q;
}

// long_tail.tail_far (samples = 0): near candidates and the feasible-set points nearest the reference.
// `known` (3): the candidates tail_select evaluated already (theta1_ref and theta1_ref -+ NEAR_OFFSET).
TailPick tail_far(const ShortModel& tm, const exact::Vec3& w, const double* ref, TailCand* known) noexcept {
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
    TailPick q = select(tm, w, ref, cand, 3 + kFarCandidates);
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

// long_tail.tail_select (samples = 0): the reference's theta1, the offsets around it, then tail_far.
TailPick tail_select(const ShortModel& tm, const exact::Vec3& w, const double* ref) noexcept {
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
    if (q.err <= kCand) return q;
    return tail_far(tm, w, ref, known);
}

// Whether the tail reaches p with outer joints q_outer, then the exact tail (long: fe, then _solve_tail, which
// maps p into the outer joints' frame as fe does: once here).
bool try_outer(const LongModel& m, const double* q_outer, const double* p, const double* tail_ref,
               double* q) noexcept {
    const exact::Vec3 w = tail_local(m, q_outer, p);
    if (!tail_feasible(m, w)) return false;
    const TailPick t = tail_select(m.tail, w, tail_ref);
    if (!(t.err <= kCand)) return false;
    for (int i = 0; i < m.k; ++i) q[i] = q_outer[i];
    for (int c = 0; c < 4; ++c) q[m.k + c] = t.q[c];
    return true;
}

// The criterion's cost: sum wrap(q - ref)^2 (long._cost, "closest").
double cost_of(const LongModel& m, const double* q, const double* ref) noexcept {
    double s = 0.0;
    for (int i = 0; i < m.n; ++i) {
        const double d = wrap_angle(q[i] - ref[i]);
        s += d * d;
    }
    return s;
}

// ----------------------------------------------------------------------------- the search (long.py)
// long._pull: PULL_STEPS minimum-norm Newton steps from the reference; its outer joints with the tail
// re-solved near the moved tail, into q where exact.
bool pull(const LongModel& m, const double* p, const double* ref, double* q) noexcept {
    const int n = m.n;
    double qp[kMaxN], J[3 * kMaxN], tip[3];
    for (int i = 0; i < n; ++i) qp[i] = ref[i];
    for (int it = 0; it < kPullSteps; ++it) {
        tip_jacobian(m, qp, false, tip, J);
        const double e[3] = {p[0] - tip[0], p[1] - tip[1], p[2] - tip[2]};
        double M[3][3], y[3];
        gram(m, J, M);
        solve3(M, e, y);
        double dq[kMaxN], big = 0.0;
        for (int c = 0; c < n; ++c) {
            double v = jt_y(J, n, c, y);
            if (!std::isfinite(v)) v = 0.0;
            dq[c] = v;
            big = exact::detail::fmax(big, std::fabs(v));
        }
        const double f = exact::detail::fmin(1.0, kMaxStepRad / exact::detail::fmax(big, 1e-300));
        for (int c = 0; c < n; ++c) qp[c] = qp[c] + dq[c] * f;
    }
    double out[kMaxN];
    for (int i = 0; i < m.k; ++i) out[i] = wrap_angle(qp[i]);
    return try_outer(m, out, p, qp + m.k, q);
}

// long._refine: projected Gauss-Newton steps on sum wrap(q - ref)^2 along the self-motion (in place).
void refine(const LongModel& m, const double* p, const double* ref, double* q, double cost, int steps) noexcept {
    const int n = m.n, k = m.k;
    double scale = 1.0;
    double step0[kMaxN], big = 0.0;  // the projected step at q (unscaled): q only moves on a win
    bool fresh = false;
    for (int it = 0; it < steps; ++it) {
        if (!(scale > 1e-3)) break;
        if (!fresh) {
            double J[3 * kMaxN], tip[3], d[kMaxN];
            tip_jacobian(m, q, false, tip, J);
            for (int i = 0; i < n; ++i) d[i] = wrap_angle(q[i] - ref[i]);
            double M[3][3], b[3], y[3];
            gram(m, J, M);
            for (int r = 0; r < 3; ++r) b[r] = dot(J + r * n, d, n);
            solve3(M, b, y);
            big = 0.0;
            for (int c = 0; c < n; ++c) {
                step0[c] = -(d[c] - (jt_y(J, n, c, y)));
                big = exact::detail::fmax(big, std::fabs(step0[c]));
            }
            fresh = true;
        }
        if (!(big > kConvergedRad)) break;  // converged (NaN too)
        const double f = scale * exact::detail::fmin(1.0, kMaxStepRad / exact::detail::fmax(big, 1e-300));
        double dq[kMaxN], outer[kMaxN], tref[4], qn[kMaxN];
        for (int c = 0; c < n; ++c) dq[c] = step0[c] * f;
        for (int i = 0; i < k; ++i) outer[i] = wrap_angle(q[i] + dq[i]);
        for (int c = 0; c < 4; ++c) tref[c] = q[k + c] + dq[k + c];
        bool win = false;
        if (try_outer(m, outer, p, tref, qn)) {
            const double cn = cost_of(m, qn, ref);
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

// long._solve_inside for one target inside (or on) the workspace: configuration into q (wrapped).
void solve_inside(const LongModel& m, const double* p, const double* ref, int steps, double* q) noexcept {
    const int n = m.n, k = m.k;
    double q_out0[kMaxN];
    for (int i = 0; i < k; ++i) q_out0[i] = wrap_angle(ref[i]);
    const double* tail_ref = ref + k;
    for (int i = 0; i < k; ++i) q[i] = q_out0[i];
    for (int c = 0; c < 4; ++c) q[k + c] = tail_ref[c];
    bool ok = pull(m, p, ref, q);                        // first start: the Newton steps from the reference
    if (!ok) ok = try_outer(m, q_out0, p, tail_ref, q);  // second start: the reference's outer joints
    if (!ok) {
        // the segment towards the planar anchor, the anchor itself last (exact inside the workspace)
        double anchor[kMaxN], delta[kMaxN], out[kMaxN];
        anchor_joints(m, p, ref, anchor);
        for (int i = 0; i < k; ++i) delta[i] = wrap_angle(anchor[i] - q_out0[i]);
        for (int j = 1; j < kSegmentPoints && !ok; ++j) {
            const double t = static_cast<double>(j) / kSegmentPoints;
            for (int i = 0; i < k; ++i) out[i] = wrap_angle(q_out0[i] + t * delta[i]);
            ok = try_outer(m, out, p, tail_ref, q);
        }
        if (!ok) {
            double tip[3];
            tip_of(m, anchor, false, tip);
            const double ea = safe_norm3(tip[0] - p[0], tip[1] - p[1], tip[2] - p[2]);
            bool inside = true;  // never a configuration outside the limits (to 1e-12 rad)
            for (int i = 0; i < n; ++i)
                if (anchor[i] < m.lower[i] - 1e-12 || anchor[i] > m.upper[i] + 1e-12) inside = false;
            if (ea < kInf && inside) {
                for (int i = 0; i < n; ++i) q[i] = anchor[i];
                ok = ea <= kCand;
            }
        }
    }
    if (ok && steps > 0) refine(m, p, ref, q, cost_of(m, q, ref), steps);
    for (int i = 0; i < n; ++i) q[i] = wrap_angle(q[i]);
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
        gram(m, J, M);
        solve3(M, e, y);
        for (int c = 0; c < n; ++c) q[c] = q[c] + (jt_y(J, n, c, y));
    }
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

LongAnswer solve_long_closest(const LongModel& m, const double* target, const double* reference,
                              const ClosestOptions& opt, double* q_out, int steps) noexcept {
    const int n = m.n;
    LongAnswer ans;
    const double p[3] = {target[0], target[1], target[2]};
    ans.workspace_gap_mm = workspace_gap(m, p);
    if (!m.full_turn || n < 6 || n > kMaxLongLinks) {  // binding limits: Python's seeded search (not ported)
        for (int i = 0; i < n && i < kMaxLongLinks; ++i) q_out[i] = 0.0;
        ans.error_mm = kInf;
        ans.status = Status::Unreachable;
        return ans;
    }
    const double tol = exact::detail::fmax(opt.tol_mm, m.tol_floor_mm);
    steps = steps < 0 ? 0 : (steps > 1000 ? 1000 : steps);
    double ref[kMaxN];
    for (int i = 0; i < n; ++i) ref[i] = reference ? wrap_angle(reference[i]) : 0.0;
    double* q = q_out;
    if (ans.workspace_gap_mm > tol)
        anchor_joints(m, p, ref, q);  // the straight pose aimed at the target: the nearest workspace point
    else
        solve_inside(m, p, ref, steps, q);
    // long._result: the forward chain on the robot's own twists, Newton polish where a reachable row misses
    double tip[3];
    tip_of(m, q, true, tip);
    double err = safe_norm3(tip[0] - p[0], tip[1] - p[1], tip[2] - p[2]);
    if (err > kCand && ans.workspace_gap_mm <= tol) {
        double qb[kMaxN], tb[3];
        for (int i = 0; i < n; ++i) qb[i] = q[i];
        polish(m, p, qb);
        tip_of(m, qb, true, tb);
        const double eb = safe_norm3(tb[0] - p[0], tb[1] - p[1], tb[2] - p[2]);
        bool keep = eb < err;
        for (int i = 0; i < n; ++i) {
            qb[i] = wrap_angle(qb[i]);
            if (qb[i] < m.lower[i] - 1e-12 || qb[i] > m.upper[i] + 1e-12) keep = false;
        }
        if (keep) {
            for (int i = 0; i < n; ++i) q[i] = qb[i];
            ans.polished = true;
            tip_of(m, q, true, tip);
            err = safe_norm3(tip[0] - p[0], tip[1] - p[1], tip[2] - p[2]);
        }
    }
    for (int r = 0; r < 3; ++r) ans.tip[r] = tip[r];
    ans.error_mm = err;
    ans.status = err <= tol ? Status::Reached : Status::Unreachable;
    return ans;
}

void solve_long_closest_batch(const LongModel& m, std::size_t count, const BatchIO& io, const ClosestOptions& opt,
                              std::size_t threads, double* gap_mm, std::uint8_t* polished, int steps) {
    const auto n = static_cast<std::size_t>(m.n);
    parallel_for(count, threads, [&](std::size_t i) {
        const double* ref = io.reference == nullptr ? nullptr : io.reference + (io.ref_rows == 1 ? 0 : i * n);
        const LongAnswer ans = solve_long_closest(m, io.targets + 3 * i, ref, opt, io.q + i * n, steps);
        for (std::size_t r = 0; r < 3; ++r) io.tip[3 * i + r] = ans.tip[r];
        io.error_mm[i] = ans.error_mm;
        io.status[i] = static_cast<std::int8_t>(ans.status);
        if (gap_mm != nullptr) gap_mm[i] = ans.workspace_gap_mm;
        if (polished != nullptr) polished[i] = ans.polished ? 1 : 0;
    });
}

}  // namespace snakeik
