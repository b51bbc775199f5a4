// The candidate search of the 2- and 4-link exact solver for the criteria, samples and joint limits that
// solve_short_closest does not answer (docs/exact_solver.md): what Python's snakeik.ik.exact.search and
// snakeik.ik.exact.limits did for a batch, here for one target.
//
// 4 links: stage 1 of criterion "closest" (theta1 of the reference and one Gauss-Newton step, eq. 9), then
// the extended candidates -- both signs of arccos of the breakpoints of the feasible set in c (eq. 7), the
// theta1 samples and, with binding limits, the theta1 values where a branch meets a limit and the midpoints
// between all of them (eq. 10) -- ranked by the criterion, two zooms around the best sample; the nearest
// reachable point of unreachable targets (eq. 8'), the nearest point found inside binding limits (a joint
// grid and projected Levenberg-Marquardt steps) and a recheck by true tip errors.  2 links: theta1 = phi,
// phi + pi and the reference's.  Candidates are ranked in the order, and with the cost formulas, of the
// Python batch path that this replaces, so that both choose the same configuration.
#include "snakeik/exact_search.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "branch_inline.hpp"
#include "clearance_common.hpp"
#include "dense_solve.hpp"
#include "search_common.hpp"
#include "snakeik/batch.hpp"
#include "snakeik/exact_branch.hpp"
#include "snakeik/geometry.hpp"
#include "snakeik/kinematics.hpp"

namespace snakeik {
namespace {

using exact::kExactCandidateMm;
using exact::kFarReaches;
using exact::kPi;
using exact::kTwoPi;
using exact::Branches4;
using exact::FeasiblePoints;
using exact::Nearest2;
using exact::Nearest4;
using exact::RealRoots;
using exact::Step;
using exact::Vec3;
using exact::detail::Eval4;
using exact::detail::fk_error;
using exact::detail::fk_theta;
using exact::detail::wrap_angle;
using snakeik::detail::obstacle_min_clearance;
using exact::detail::clamp_step;
using exact::detail::distance3;
using exact::detail::fit_into_range;
using exact::detail::fold_offset;
using exact::detail::kFoldCount;
using exact::detail::kFoldSteps;
using exact::detail::kFullTurnSlackRad;
using exact::detail::kGainMax;
using exact::detail::kNotExact;
using exact::detail::kNotExactSelect;
using exact::detail::kRefineMaxRad;
using exact::detail::kRefineMinSq;
using exact::detail::segment_point_distance;
using exact::detail::sq_dist;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// --- snakeik.ik.exact.model, search, limits and snakeik.ik.redundancy
constexpr double kLimitSlackRad = 1e-12;     // LIMIT_SLACK_RAD
constexpr double kLimitsTieWeight = 1e-9;    // _LIMITS_TIE_WEIGHT
constexpr double kClearanceTieWeight = 1e-6;  // _CLEARANCE_TIE_WEIGHT, mm per rad
constexpr double kMinHalfRangeRad = 1e-12;   // _MIN_HALF_RANGE_RAD
constexpr double kZoom[8] = {-1.0, -0.75, -0.5, -0.25, 0.25, 0.5, 0.75, 1.0};  // _ZOOM
constexpr int kZoomLevels = 2;
constexpr int kTheta2Bisections = 30;  // THETA2_BISECTIONS
constexpr int kTheta2BisectionsBounded = 12;  // SearchOptions::bounded: the crossing to 2^-12 of its bracket
constexpr int kTheta2Crossings = 4;    // THETA2_CROSSINGS
constexpr double kCosSlack = 1e-12;    // _COS_SLACK
constexpr double kTheta2NearRad = 0.5 * kPi;
constexpr int kGrid4 = 6, kGrid2 = 17;  // GRID_4, GRID_2
constexpr int kLmStarts = 6, kLmSteps = 30;
constexpr double kLmDampingStart = 1e-3, kLmAccept = 0.3, kLmReject = 10.0;
constexpr double kLmDampingMin = 1e-12, kLmDampingMax = 1e8, kLmDiagFloor = 1e-9;

// Targets per thread below which extra threads are not started (a search costs ~10-100 us).
constexpr std::size_t kMinSearchesPerThread = 64;


inline double clip(double v, double lo, double hi) noexcept { return v < lo ? lo : (v > hi ? hi : v); }

// numpy's float remainder (npy_divmod): the sign of the divisor.
inline double np_mod(double a, double b) noexcept {
    double mod = std::fmod(a, b);
    if (mod != 0.0) {
        if ((b < 0) != (mod < 0)) mod += b;
    } else {
        mod = std::copysign(0.0, b);
    }
    return mod;
}

inline bool bounded(const ShortModel& m, int i) noexcept {
    return m.upper[i] - m.lower[i] < kTwoPi - kFullTurnSlackRad;
}

// Joint i's angle `angle` (offset removed) wrapped and fitted into its limits (redundancy.fit_into_limits: the
// representative inside [lo, hi], or the one that leaves the range least) into v, and whether it is within
// LIMIT_SLACK_RAD of them.
inline bool fit_joint(const ShortModel& m, int i, double angle, double& v) noexcept {
    const double lo = m.lower[i], hi = m.upper[i];
    v = fit_into_range(wrap_angle(angle), lo, hi);
    return std::max(std::max(lo - v, v - hi), 0.0) <= kLimitSlackRad;
}

// fit_joint of joint i's DH angle `theta`.
inline bool joint_fit(const ShortModel& m, int i, double theta, double& v) noexcept {
    return fit_joint(m, i, theta - m.offset[i], v);
}

// redundancy.fit_into_limits (no reference) of joint angles `v_in` (n).
void fit_into_limits(const ShortModel& m, const double* v_in, double* out) noexcept {
    for (int i = 0; i < m.n; ++i) fit_joint(m, i, v_in[i], out[i]);
}

// batch.to_joint: DH angles -> joint angles (offsets removed; wrapped, or fitted into the limits).
inline void to_joint(const ShortModel& m, const double* theta, double* q) noexcept {
    double d[4] = {0.0, 0.0, 0.0, 0.0};
    for (int i = 0; i < m.n; ++i) d[i] = theta[i] - m.offset[i];
    if (m.full_turn) {
        for (int i = 0; i < m.n; ++i) q[i] = wrap_angle(d[i]);
    } else {
        fit_into_limits(m, d, q);
    }
}

inline void clip_limits(const ShortModel& m, double* q) noexcept {
    for (int i = 0; i < m.n; ++i) q[i] = clip(q[i], m.lower[i], m.upper[i]);
}

// to_joint(theta) into q, joint by joint, and whether every joint is within LIMIT_SLACK_RAD of its limits
// (limit_violation(q) <= LIMIT_SLACK_RAD); stops at the first joint outside (q is then incomplete).
inline bool joint_inside(const ShortModel& m, const double* theta, double* q) noexcept {
    if (m.full_turn) {
        for (int i = 0; i < m.n; ++i) q[i] = wrap_angle(theta[i] - m.offset[i]);
        return true;
    }
    for (int i = 0; i < m.n; ++i)
        if (!joint_fit(m, i, theta[i], q[i])) return false;
    return true;
}

// redundancy.limit_violation
inline double limit_violation(const ShortModel& m, const double* q) noexcept {
    double v = 0.0;
    for (int i = 0; i < m.n; ++i) {
        const double o = std::max(std::max(m.lower[i] - q[i], q[i] - m.upper[i]), 0.0);
        v = i == 0 ? o : std::max(v, o);
    }
    return v;
}

// redundancy.joint_distance
inline double joint_distance(const double* q, const double* ref, int n) noexcept {
    double s = 0.0;
    for (int i = 0; i < n; ++i) {
        const double d = wrap_angle(q[i] - ref[i]);
        s += d * d;
    }
    return std::sqrt(s);
}

// redundancy.limits_cost
inline double limits_cost(const ShortModel& m, const double* q) noexcept {
    double s = 0.0;
    for (int i = 0; i < m.n; ++i) {
        const double lo = m.lower[i], hi = m.upper[i];
        if (!(std::isfinite(lo) && std::isfinite(hi))) continue;
        const double mid = 0.5 * (lo + hi);
        const double half = std::max(0.5 * (hi - lo), kMinHalfRangeRad);
        const double z = (q[i] - mid) / half;
        s += z * z;
    }
    return s;
}



// One candidate: DH angles and its error measure (violation measure, or the true tip error), mm.
using Cand = SearchCandidate;

struct Ctx {
    const ShortModel& m;
    const ShortLimits& lim;
    SearchWork& w;
    double x, y, z;
    const double* ref;  // joint space (n)
    double shift[4];    // reference + offsets (DH)
    double t1_ref, t3_ref;
    double tol, exact_mm;
    Criterion crit;
    int samples;
    bool tracking;
    bool fk_errors;
    const SearchOptions* opt = nullptr;  // the obstacles of criterion Clearance
    bool t1_ready = false;  // work.t1 holds this target's extended theta1 candidates (the recheck's search)
    bool defer = true;      // the first search may defer the angles of branches that cannot be valid
    bool bounded = false;   // SearchOptions::bounded applies: closest, no samples, 4 links, binding limits
};

// redundancy.min_clearance of joint configuration q (bound=True; clearance_common.hpp), mm; +inf without
// obstacles.  A candidate that cannot win needs no exact value: once the clearance is known to be <= cutoff, -inf.
double min_clearance(const Ctx& c, const double* q, double cutoff) noexcept {
    const SearchOptions& o = *c.opt;
    double pts[5 * 3];
    if (o.spheres == 0 && (o.meshes == nullptr || o.meshes->count == 0)) return kInf;
    fk_points(c.lim.chain, q, pts);
    return obstacle_min_clearance(pts, c.m.n, o.centers, o.radii, o.spheres, o.link_radius, o.meshes, cutoff);
}

inline double err_of(const Ctx& c, const double* th, double viol) noexcept {
    return c.fk_errors ? fk_error(c.m, th, c.x, c.y, c.z) : viol;
}

// The four branches at t1 (batch.branches4) as candidates.  Where neither root is within tol_mm by violation
// (and the errors are violation measures) no candidate can be chosen or count as reached, so their angles are
// not computed: th = (t1, 0, 0, 0) (a zoom around such a candidate, the fallback of a ranking without a valid
// one, needs only its theta1).  `valid_only`: with true tip errors, a candidate outside the joint limits gets
// error inf without its forward chain (the recheck with binding limits takes only a valid answer).
inline void cands_at(const Ctx& c, double t1, Cand* out, bool valid_only = false) noexcept {
    Eval4 e;
    exact::detail::eval4_roots(c.m, t1, c.x, c.y, c.z, e);
    if (!c.fk_errors && !(e.viol[0] <= c.tol) && !(e.viol[1] <= c.tol)) {
        for (int j = 0; j < 4; ++j) {
            out[j].th[0] = t1;
            out[j].th[1] = out[j].th[2] = out[j].th[3] = 0.0;
            out[j].err = e.viol[j / 2];
        }
        return;
    }
    if (valid_only && (c.fk_errors || c.defer)) {
        double q1;
        if (!c.m.full_turn && !joint_fit(c.m, 0, t1, q1)) {
            // theta1 outside its limits: none of the four is valid.  With true tip errors (the recheck) they are
            // not reached either (error inf); otherwise their errors stay and their angles are deferred (NaN)
            for (int j = 0; j < 4; ++j) {
                out[j].th[0] = t1;
                out[j].th[1] = c.fk_errors ? 0.0 : kNaN;
                out[j].th[2] = out[j].th[3] = 0.0;
                out[j].err = c.fk_errors ? kInf : e.viol[j / 2];
            }
            return;
        }
    }
    exact::detail::eval4_angles(c.m, &c.t3_ref, e);
    for (int j = 0; j < 4; ++j) {
        exact::detail::eval4_theta(e, t1, j, out[j].th);
        if (valid_only && c.fk_errors) {
            double q[4];
            if (!joint_inside(c.m, out[j].th, q)) {
                out[j].err = kInf;
                continue;
            }
        }
        out[j].err = err_of(c, out[j].th, e.viol[j / 2]);
    }
}

// Branch j at t1 (batch.branch4_one).
inline Cand one_at(const Ctx& c, double t1, int j) noexcept {
    const exact::BranchState s = exact::branch_state(c.m, t1, c.x, c.y, c.z, j, false, &c.t3_ref);
    Cand o;
    for (int k = 0; k < 4; ++k) o.th[k] = s.theta[k];
    o.err = err_of(c, o.th, s.viol);
    return o;
}

// search._Selection
struct Pick {
    int j = 0;
    bool ok = false;
};

// search._select: the first candidate of least criterion cost among the valid ones (within tol_mm and, for
// ranges that are not full turns, inside the limits); exact candidates (within EXACT_CANDIDATE_MM) first.
Pick select(const Ctx& c, const Cand* cand, int count, unsigned char* kin = nullptr) noexcept {
    const ShortModel& m = c.m;
    Pick p;
    double best = kInf;
    bool best_valid = false;
    for (int k = 0; k < count; ++k) {
        const double e = cand[k].err;
        const bool in_tol = e <= c.tol;
        if (kin != nullptr) kin[k] = in_tol ? 1 : 0;
        if (!in_tol) continue;  // cost inf
        double cost;
        bool valid = true;
        if (c.crit == Criterion::Closest && m.full_turn) {
            cost = std::sqrt(sq_dist(cand[k].th, c.shift, m.n));
        } else {
            double q[4];
            if (!joint_inside(m, cand[k].th, q)) continue;  // outside the limits: not valid
            const double dist = joint_distance(q, c.ref, m.n);
            if (c.crit == Criterion::Closest) {
                cost = dist;
            } else if (c.crit == Criterion::Limits) {
                cost = limits_cost(m, q) + kLimitsTieWeight * dist;
            } else {  // maximise clearance; among (numerically) equal clearances prefer the reference
                // it can win only with a clearance above this (cost below best after the penalty below)
                const double penalty = e <= c.exact_mm ? 0.0 : kNotExactSelect;
                const double cutoff = best < kInf ? kClearanceTieWeight * dist + penalty - best : -kInf;
                cost = -min_clearance(c, q, cutoff) + kClearanceTieWeight * dist;
            }
        }
        if (!(e <= c.exact_mm)) cost = cost + kNotExactSelect;
        if (cost < best) {
            best = cost;
            p.j = k;
            best_valid = valid;
        }
    }
    p.ok = best_valid && best < kInf;
    return p;
}

// search._Search for one target.
struct Search {
    double q[4] = {};
    bool found = false, unreached = false;
};

Search search(const Ctx& c);

// ----------------------------------------------------------------------------- stage 1 ("closest", 4 links)
struct Stage1 {
    Cand chosen;
    bool ok = false, past_end = false, fast_turn = false;
};

// search._stage1_closest
Stage1 stage1_closest(const Ctx& c) noexcept {
    Cand cand[5];
    cands_at(c, c.t1_ref, cand);
    double d_all[5];
    int j_exact = 0;
    double d_best = kInf, near = kInf;
    for (int j = 0; j < 4; ++j) {
        d_all[j] = sq_dist(cand[j].th, c.shift, 4);
        if (cand[j].err <= c.exact_mm) {
            if (d_all[j] < d_best) {
                d_best = d_all[j];
                j_exact = j;
            }
        } else if (d_all[j] < near) {
            near = d_all[j];
        }
    }
    const Step st = exact::branch_gn_step(c.m, c.t1_ref, c.x, c.y, c.z, j_exact, c.shift);
    double delta = clamp_step(st.step);
    if (!std::isfinite(d_best)) delta = 0.0;
    cand[4] = one_at(c, c.t1_ref + delta, j_exact);
    d_all[4] = sq_dist(cand[4].th, c.shift, 4);
    int chosen = 0;
    bool ok;
    if (!c.m.full_turn) {
        const Pick p = select(c, cand, 5);
        chosen = p.j;
        ok = p.ok;
    } else {
        double best = kInf;
        for (int k = 0; k < 5; ++k) {
            if (!(cand[k].err <= c.tol)) continue;
            const double cost = cand[k].err <= c.exact_mm ? d_all[k] : d_all[k] + kNotExact;
            if (cost < best) {
                best = cost;
                chosen = k;
            }
        }
        ok = std::isfinite(best);
    }
    Stage1 s;
    s.chosen = cand[chosen];
    s.ok = ok;
    const double d_chosen = d_all[chosen];
    s.fast_turn = st.gain > kGainMax && d_chosen > kRefineMinSq;
    s.past_end = near < d_chosen;
    return s;
}

// search._fold_refine
Cand fold_refine(const Ctx& c, const Cand& best) noexcept {
    Cand cand[1 + 4 * kFoldCount];
    cand[0] = best;
    for (int i = 0; i < kFoldCount; ++i) cands_at(c, best.th[0] + fold_offset(i), cand + 1 + 4 * i);
    const int j = select(c, cand, 1 + 4 * kFoldCount).j;
    Cand cur = cand[j];
    const int bj = (j > 0 ? j - 1 : 0) % 4;
    for (int s = 0; s < kFoldSteps; ++s) {
        const double step = exact::branch_gn_step(c.m, cur.th[0], c.x, c.y, c.z, bj, c.shift).step;
        Cand next = one_at(c, cur.th[0] + clamp_step(step), bj);
        if (j == 0) next.err = kInf;
        const Cand pair[2] = {cur, next};
        cur = pair[select(c, pair, 2).j];
    }
    return cur;
}

// The feasible-set candidates of _extended_theta1 without samples or limits: theta1_ref, phi + psi, phi - psi.
int end_theta1(const Ctx& c, double* t1) noexcept {
    FeasiblePoints fp;
    exact::feasible_points(c.m, c.x, c.y, c.z, fp);
    t1[0] = c.t1_ref;
    for (int k = 0; k < 15; ++k) {
        const double psi = std::acos(exact::detail::clip1(fp.c[k]));
        t1[1 + k] = fp.phi + psi;
        t1[16 + k] = fp.phi - psi;
    }
    return 31;
}

// search._refine_near_end
Cand refine_near_end(const Ctx& c, const Stage1& s1) noexcept {
    Cand cand[1 + 4 * 31];
    cand[0] = s1.chosen;
    double t1[31];
    end_theta1(c, t1);
    for (int i = 0; i < 31; ++i) {
        cands_at(c, t1[i], cand + 1 + 4 * i);
        if (!s1.past_end)
            for (int j = 0; j < 4; ++j) cand[1 + 4 * i + j].err = kInf;
    }
    return fold_refine(c, cand[select(c, cand, 1 + 4 * 31).j]);
}

// ----------------------------------------------------------------------------- limit crossings (eq. 10)
// DH values of joint k's two limits, or none where its range is a full turn or more (limits._dh_limits).
inline int dh_limits(const ShortModel& m, int k, double out[2]) noexcept {
    if (!bounded(m, k)) return 0;
    out[0] = m.lower[k] + m.offset[k];
    out[1] = m.upper[k] + m.offset[k];
    return 2;
}

// limits.crossing_theta1: theta1 where joint 1, 4 or 3 of some branch is at a limit (NaN: none).
void crossing_theta1(const Ctx& c, std::vector<double>& t) {
    const ShortModel& m = c.m;
    const double r = std::hypot(c.x, c.y), phi = std::atan2(c.y, c.x);
    const double K0 = exact::k0(m, c.x * c.x + c.y * c.y + c.z * c.z);
    double lim[2];
    for (int i = 0, k = dh_limits(m, 0, lim); i < k; ++i) t.push_back(lim[i]);
    for (int i = 0, k = dh_limits(m, 3, lim); i < k; ++i) {
        const exact::CQuad q = exact::c_quadratic_at(m, r, K0, m.a[2] + m.a[3] * std::cos(lim[i]));
        const RealRoots rr = exact::real_roots(q.a, q.b, q.c);
        for (int s = 0; s < 2; ++s) {
            double cc = rr.count == 0 ? kNaN : (s == 0 ? rr.r1 : rr.r2);
            cc = std::fabs(cc) <= 1.0 + kCosSlack ? exact::detail::clip1(cc) : kNaN;
            const double psi = std::acos(cc);
            t.push_back(phi + psi);
            t.push_back(phi - psi);
        }
    }
    const double a1 = m.a[0], a2 = m.a[1], a3 = m.a[2];
    const double e1 = m.eps[0], e2 = m.eps[1];
    for (int i = 0, k = dh_limits(m, 2, lim); i < k; ++i) {
        const double s3 = std::sin(lim[i]), c3 = std::cos(lim[i]);
        const double al = -2.0 * a1 * r * s3;
        const double be = -2.0 * e1 * e2 * r * (a3 + a2 * c3);
        const double ga = -K0 * s3;
        const double R = std::hypot(al, be);
        const double ratio = ga / R;
        const double w = std::fabs(ratio) <= 1.0 + kCosSlack ? std::acos(exact::detail::clip1(ratio)) : kNaN;
        const double d = std::atan2(be, al);
        t.push_back(phi + d + w);
        t.push_back(phi + d - w);
    }
}

// batch.branches4_sorted at t1: the two roots ordered by u (branches 0, 1: the larger).
inline void branches4_sorted(const Ctx& c, double t1, double* th, double* viol) noexcept {
    Eval4 e;
    exact::detail::eval4_roots(c.m, t1, c.x, c.y, c.z, e);
    if (!(e.viol[0] <= c.tol) && !(e.viol[1] <= c.tol)) {
        // no branch within tol_mm: no bracket ends here, whatever the angles and the order
        for (int j = 0; j < 4; ++j) {
            viol[j] = e.viol[j / 2];
            for (int k = 0; k < 4; ++k) th[4 * j + k] = k == 0 ? t1 : 0.0;
        }
        return;
    }
    exact::detail::eval4_angles(c.m, &c.t3_ref, e);
    const bool swap = std::cos(e.t4[0]) < std::cos(e.t4[2]);
    for (int j = 0; j < 4; ++j) {
        const int src = swap ? (j + 2) % 4 : j;
        exact::detail::eval4_theta(e, t1, src, th + 4 * j);
        viol[j] = e.viol[src / 2];
    }
}

// batch.theta2_sorted: theta2 (DH) of branch b of branches4_sorted only.
inline double theta2_sorted(const Ctx& c, double t1, int b) noexcept {
    const exact::Roots r = exact::detail::roots(c.m, c.x, c.y, c.z, t1);
    const double u = b < 2 ? exact::detail::nmax(r.u1, r.u2) : -exact::detail::nmax(-r.u1, -r.u2);
    const exact::RootTerms t = exact::detail::root_terms(c.m, r.K, u);
    return exact::detail::theta2(c.m, r.at_q, b % 2 == 0 ? t.s4 : -t.s4, t.wx);
}

// limits.theta2_crossings: theta1 next to where theta2 of a (u-ordered) branch is at a limit, bisected from the
// brackets along the sorted closed circle of candidates `t` (size S); appended to `out` (NaN: none), 16 values
// (4 crossings x 4 branches) per limit.
void theta2_crossings(const Ctx& c, const std::vector<double>& t, std::vector<double>& out) {
    double lim[2];
    if (dh_limits(c.m, 1, lim) == 0) return;
    std::vector<double>& ts = c.w.t1_sorted;
    ts.assign(t.begin(), t.end());
    std::sort(ts.begin(), ts.end());
    ts.push_back(ts.front() + kTwoPi);  // close the circle
    const std::size_t S = ts.size();
    std::vector<double>& th = c.w.sorted_theta;
    std::vector<double>& viol = c.w.sorted_viol;
    th.resize(16 * S);
    viol.resize(4 * S);
    for (std::size_t s = 0; s < S; ++s) branches4_sorted(c, ts[s], th.data() + 16 * s, viol.data() + 4 * s);
    for (int side_i = 0; side_i < 2; ++side_i) {
        const double side = side_i == 0 ? 1.0 : -1.0, limit = lim[side_i];
        double found[kTheta2Crossings][4];
        for (auto& row : found)
            for (double& v : row) v = kNaN;
        for (int b = 0; b < 4; ++b) {
            int n_found = 0;
            bool prev_ok = false, prev_near = false, prev_inside = false;
            for (std::size_t s = 0; s < S && n_found < kTheta2Crossings; ++s) {
                const double gap = wrap_angle(th[16 * s + 4 * b + 1] - limit);
                const bool ok = viol[4 * s + b] <= c.tol;
                const bool near = std::fabs(gap) < kTheta2NearRad;
                const bool inside = side * gap >= 0.0;
                if (s > 0 && prev_ok && ok && prev_near && near && prev_inside != inside) {
                    // the bracket [ts[s - 1], ts[s]]: THETA2_BISECTIONS steps, keep the end inside the limit
                    double lo = ts[s - 1], hi = ts[s];
                    const bool lo_inside = prev_inside;
                    for (int it = 0; it < (c.bounded ? kTheta2BisectionsBounded : kTheta2Bisections); ++it) {
                        const double mid = 0.5 * (lo + hi);
                        const double t2 = theta2_sorted(c, mid, b);
                        const bool same = (side * wrap_angle(t2 - limit) >= 0.0) == lo_inside;
                        if (same) {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    found[n_found++][b] = lo_inside ? lo : hi;
                }
                prev_ok = ok;
                prev_near = near;
                prev_inside = inside;
            }
        }
        for (auto& row : found)
            for (double v : row) out.push_back(v);
    }
}

// Whether the theta1 interval [A, B] (B - A < 2 pi, DH angles) meets joint 1's range modulo 2 pi, both widened by
// 1e-9 rad (true where joint 1 is not bounded): a candidate outside it is never valid.
bool meets_joint1(const ShortModel& m, double A, double B) noexcept {
    if (!bounded(m, 0)) return true;
    const double L = m.lower[0] + m.offset[0], H = m.upper[0] + m.offset[0];
    A -= 1e-9;
    B += 1e-9;
    const double start = L + np_mod(A - L, kTwoPi);  // the copy of A in [L, L + 2 pi)
    return start <= H || start - kTwoPi + (B - A) >= L;
}

// limits.limited_theta1: `t` (the candidates without the limits) becomes the sorted candidates over one turn
// from t[0] with the limit crossings, then the midpoint after each of them.
void limited_theta1(const Ctx& c, std::vector<double>& t) {
    crossing_theta1(c, t);
    const double phi0 = t[0];
    for (double& v : t) {
        if (!std::isfinite(v)) v = phi0;
        v = phi0 + np_mod(v - phi0, kTwoPi);
    }
    if (c.bounded) {
        // existence only: a candidate outside joint 1's range is never valid, and joint 1's limits themselves are
        // candidates (crossing_theta1), so the brackets of theta2's crossings inside the range stay whole
        const ShortModel& m = c.m;
        const auto outside = [&m](double v) noexcept { return !meets_joint1(m, v, v); };
        t.erase(std::remove_if(t.begin(), t.end(), outside), t.end());
    }
    const std::size_t base = t.size();
    theta2_crossings(c, t, t);
    for (std::size_t i = base; i < t.size(); ++i)
        t[i] = std::isfinite(t[i]) ? phi0 + np_mod(t[i] - phi0, kTwoPi) : phi0;
    std::sort(t.begin(), t.end());
    if (c.bounded) return;  // existence only: every in-limit arc ends at a crossing or a feasible-set end
    const std::size_t T = t.size();
    t.resize(2 * T);
    for (std::size_t i = 0; i < T; ++i) {
        const double nxt = i + 1 < T ? t[i + 1] : t[0] + kTwoPi;
        t[T + i] = 0.5 * (t[i] + nxt);
    }
}

// search._extended_theta1 (4 links)
void extended_theta1(const Ctx& c, int samples, bool nearest_only, std::vector<double>& t) {
    FeasiblePoints fp;
    exact::feasible_points(c.m, c.x, c.y, c.z, fp);
    double psi[15];
    for (int k = 0; k < 15; ++k) psi[k] = std::acos(exact::detail::clip1(fp.c[k]));
    t.clear();
    if (nearest_only) {
        const double psi_ref = wrap_angle(c.t1_ref - fp.phi);
        int best = 0;
        double best_gap = kInf;
        bool any = false;
        for (int k = 0; k < 15; ++k) {
            double gap = std::fabs(psi[k] - std::fabs(psi_ref));
            if (!(fp.viol[k] <= c.exact_mm)) gap = fp.viol[k] <= c.tol ? gap + 10.0 : kInf;
            if (!any || gap < best_gap) {
                best_gap = gap;
                best = k;
                any = true;
            }
        }
        t.push_back(fp.phi + (psi_ref < 0 ? -psi[best] : psi[best]));
    } else {
        t.push_back(c.t1_ref);
        for (int k = 0; k < 15; ++k) t.push_back(fp.phi + psi[k]);
        for (int k = 0; k < 15; ++k) t.push_back(fp.phi - psi[k]);
    }
    const double spacing = kTwoPi / (samples + 1);
    for (int k = 1; k <= samples; ++k) t.push_back(c.t1_ref + spacing * k);
    if (c.m.binding) limited_theta1(c, t);
}

// ----------------------------------------------------------------------------- the extended search
struct First {  // stage 1's choice, a candidate of the extended ranking ("closest", 4 links)
    Cand cand;
    bool found;
    double q[4];
    bool todo;
};

// search._zoom: two 4x finer theta1 grids, each one sample spacing either side of the best so far.
Pick zoom(const Ctx& c, Cand& best, int samples, Pick sel) noexcept {
    const double spacing = kTwoPi / (samples + 1);
    for (int level = 0; level < kZoomLevels; ++level) {
        Cand z[1 + 4 * 8];
        z[0] = best;
        double scale = 1.0;
        for (int l = 0; l < level; ++l) scale *= 4.0;
        for (int i = 0; i < 8; ++i) cands_at(c, best.th[0] + spacing * kZoom[i] / scale, z + 1 + 4 * i);
        sel = select(c, z, 1 + 4 * 8);
        best = z[sel.j];
    }
    return sel;
}

// search._extended_search for one target (the rows stage 1 leaves)
Search extended_search(const Ctx& c, const First* first) {
    const ShortModel& m = c.m;
    Search out;
    if (first != nullptr) {
        for (int i = 0; i < m.n; ++i) out.q[i] = first->q[i];
        out.found = first->found;
        if (!first->todo) return out;
    }
    const int samples = m.binding && !c.bounded ? std::max(c.samples, kDefaultSamples) : c.samples;
    std::vector<Cand>& cands = c.w.cand;
    int count = 0, k_first = 0;
    if (m.n == 2) {
        const double phi = std::atan2(c.y, c.x);
        const double t1s[3] = {phi, phi + kPi, c.t1_ref};
        cands.resize(4);
        int k = 0;
        if (first != nullptr) cands[k++] = first->cand;
        for (double t1 : t1s) {
            double th2[2], d;
            exact::branches2(m, t1, c.x, c.y, c.z, th2, d);
            cands[k].th[0] = th2[0];
            cands[k].th[1] = th2[1];
            cands[k].th[2] = cands[k].th[3] = 0.0;
            cands[k].err = d;
            ++k;
        }
        count = k;
    } else {
        const bool nearest_only = first != nullptr && samples == 0 && !m.binding;
        std::vector<double>& t1 = c.w.t1;
        // the recheck with binding limits has the first search's theta1 candidates (the same target, samples and
        // tolerance: they do not depend on the error measure)
        if (!(c.t1_ready && m.binding && c.w.t1_valid)) {
            extended_theta1(c, samples, nearest_only, t1);
            c.w.t1_valid = true;
        }
        cands.resize(1 + 4 * t1.size());
        int k = 0;
        if (first != nullptr) cands[k++] = first->cand;
        k_first = k;
        // with binding limits: the recheck takes only a valid answer; the first search defers the angles of
        // branches whose theta1 is outside joint 1's limits (never valid; only the limit-violation fallback
        // below may need them)
        const bool valid_only = m.binding;
        for (double t : t1) {
            cands_at(c, t, cands.data() + k, valid_only);
            k += 4;
        }
        count = k;
    }
    Cand* cand = cands.data();
    c.w.kin.resize(static_cast<std::size_t>(count));
    unsigned char* kin = c.w.kin.data();
    const Pick p0 = select(c, cand, count, kin);
    Pick sel = p0;
    Cand best = cand[p0.j];
    if (samples > 0 && m.n == 4) sel = zoom(c, best, samples, p0);
    to_joint(m, best.th, out.q);
    out.found = sel.ok;
    bool kin_any = false;
    for (int k = 0; k < count; ++k) kin_any = kin_any || kin[k] != 0;
    if (!sel.ok && kin_any) {
        // reachable kinematically but not within the limits: least violation as a start of the search
        double best_lv = kInf;
        int jb = 0;
        bool any = false;
        for (int k = 0; k < count; ++k) {
            double lv = kInf;
            if (kin[k] != 0) {
                if (std::isnan(cand[k].th[1]) && k >= k_first) {
                    // deferred angles: joint 1's violation is a lower bound of the candidate's; where it cannot
                    // beat the best so far the angles are not needed, else the four branches at its theta1
                    double q1;
                    joint_fit(m, 0, cand[k].th[0], q1);
                    const double v1 = std::max(std::max(m.lower[0] - q1, q1 - m.upper[0]), 0.0);
                    if (any && !(v1 < best_lv)) continue;
                    Ctx full = c;
                    full.defer = false;
                    const int g = k_first + 4 * ((k - k_first) / 4);
                    cands_at(full, cand[k].th[0], cand + g);
                }
                // limit_violation(to_joint(theta)), joint by joint: stop where it cannot beat the best so far
                double worst = 0.0;
                bool beaten = false;
                for (int i = 0; i < m.n && !beaten; ++i) {
                    double v;
                    joint_fit(m, i, cand[k].th[i], v);
                    const double o = std::max(std::max(m.lower[i] - v, v - m.upper[i]), 0.0);
                    worst = i == 0 ? o : std::max(worst, o);
                    beaten = any && !(worst < best_lv);
                }
                if (beaten) continue;
                lv = worst;
            }
            if (!any || lv < best_lv) {
                best_lv = lv;
                jb = k;
                any = true;
            }
        }
        to_joint(m, cand[jb].th, out.q);
    }
    out.unreached = !out.found && !kin_any;
    return out;
}

Search solve_reachable(const Ctx& c);

// search._stage1, then the extended search
Search search(const Ctx& c) {
    const ShortModel& m = c.m;
    if (!(c.crit == Criterion::Closest && m.n == 4)) return extended_search(c, nullptr);
    First f;
    if (c.samples > 0 && !m.binding) {
        // the answer without samples, so that samples never make "closest" farther
        double q[4];
        bool found;
        if (m.full_turn) {
            const double p[3] = {c.x, c.y, c.z};
            const ShortAnswer a = solve_short_closest(m, p, c.ref, ClosestOptions{c.tol, c.tracking});
            for (int i = 0; i < 4; ++i) q[i] = a.q[i];
            found = a.status == Status::Reached;
        } else {
            Ctx c0 = c;
            c0.samples = 0;
            const Search s = solve_reachable(c0);
            for (int i = 0; i < 4; ++i) q[i] = s.q[i];
            found = s.found;
        }
        for (int i = 0; i < 4; ++i) f.cand.th[i] = (found ? q[i] : 0.0) + m.offset[i];
        f.cand.err = found ? fk_error(m, f.cand.th, c.x, c.y, c.z) : kInf;
        f.found = found && f.cand.err <= c.exact_mm;
        for (int i = 0; i < 4; ++i) f.q[i] = q[i];
        f.todo = true;
        return extended_search(c, &f);
    }
    const Stage1 s1 = stage1_closest(c);
    f.cand = s1.chosen;
    f.found = s1.ok && s1.chosen.err <= c.exact_mm;
    if (f.found) {
        Cand q = s1.chosen;
        if ((s1.past_end || s1.fast_turn) && c.samples == 0 && !m.binding) q = refine_near_end(c, s1);
        to_joint(m, q.th, f.q);
    }
    f.todo = c.samples > 0 || !f.found;
    return extended_search(c, &f);
}

// search._recheck (4 links): a configuration `q` that misses tol_mm by the forward chain is solved again with true
// tip errors for every candidate (a safety net for rounding near singular configurations); an unreachable one
// keeps its nearest point unless the recheck finds the target (with binding limits: only a recheck that finds it).
void recheck(const Ctx& c, double* q, bool& found, bool unreached) {
    const ShortModel& m = c.m;
    if (m.n != 4) return;
    double th[4];
    for (int i = 0; i < 4; ++i) th[i] = q[i] + m.offset[i];
    if (!(fk_error(m, th, c.x, c.y, c.z) > c.tol)) return;
    Ctx cf = c;
    cf.fk_errors = true;
    cf.t1_ready = m.binding;
    const Search again = solve_reachable(cf);
    if (m.binding ? again.found : (again.found || !unreached)) {
        for (int i = 0; i < 4; ++i) q[i] = again.q[i];
        found = again.found;
    }
}

// search._solve_reachable: the search, clipped into the limits; without true tip errors, rechecked with them.
Search solve_reachable(const Ctx& c) {
    Search s = search(c);
    if (!c.m.full_turn) clip_limits(c.m, s.q);
    if (!c.fk_errors) recheck(c, s.q, s.found, s.unreached);
    return s;
}

// ----------------------------------------------------------------------------- nearest points
// search._nearest_reachable (eq. 8' for 4 links, closed form for 2)
void nearest_reachable(const Ctx& c, double* q) noexcept {
    const ShortModel& m = c.m;
    if (m.n == 4) {
        const Nearest4 nr = exact::nearest4_closed(m, c.x, c.y, c.z, c.t1_ref);
        to_joint(m, nr.theta, q);
        return;
    }
    Nearest2 nr;
    exact::nearest2(m, c.x, c.y, c.z, c.t1_ref, nr);
    double best = kInf;
    for (int k = 0; k < 3; ++k) {
        double qk[2];
        to_joint(m, nr.theta[k], qk);
        const double cost = nr.dist[k] + 1e-9 * joint_distance(qk, c.ref, 2);
        if (k == 0 || cost < best) {
            best = cost;
            q[0] = qk[0];
            q[1] = qk[1];
        }
    }
}

// The tip of configuration q on the robot's chain and the position Jacobian there (kinematics.hpp's jacobian from
// one walk down the chain: column i = z_{i-1} x (tip - o_{i-1})), d tip / d q (3, n) row-major; returns
// |tip - p|^2 and r = tip - p.
double tip_jacobian(const ShortLimits& L, int n, const double* q, const double* p, double* r, double* J) noexcept {
    double z[4][3], o[4][3];
    double x[3] = {1, 0, 0}, y[3] = {0, 1, 0}, zz[3] = {0, 0, 1}, pos[3] = {0, 0, 0};
    for (int i = 0; i < n; ++i) {
        for (int k = 0; k < 3; ++k) {
            z[i][k] = zz[k];
            o[i][k] = pos[k];
        }
        const double th = q[i] + L.chain.theta_offset[i];
        const double cs = std::cos(th), sn = std::sin(th);
        const double ca = L.cos_alpha[i], sa = L.sin_alpha[i], a = L.chain.a[i], d = L.chain.d[i];
        double u[3], v[3];
        for (int k = 0; k < 3; ++k) {
            u[k] = cs * x[k] + sn * y[k];
            v[k] = cs * y[k] - sn * x[k];
        }
        for (int k = 0; k < 3; ++k) {
            pos[k] += a * u[k] + d * zz[k];
            x[k] = u[k];
            const double zk = zz[k];
            y[k] = ca * v[k] + sa * zk;
            zz[k] = ca * zk - sa * v[k];
        }
    }
    for (int i = 0; i < n; ++i) {
        const double dx = pos[0] - o[i][0], dy = pos[1] - o[i][1], dz = pos[2] - o[i][2];
        J[0 * n + i] = z[i][1] * dz - z[i][2] * dy;
        J[1 * n + i] = z[i][2] * dx - z[i][0] * dz;
        J[2 * n + i] = z[i][0] * dy - z[i][1] * dx;
    }
    for (int k = 0; k < 3; ++k) r[k] = pos[k] - p[k];
    return r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
}

// limits._projected_lm for one start: LM_STEPS projected Levenberg-Marquardt steps on |fk(q) - p|^2 in the box
// (the forward chain and the Jacobian of the robot's chain, one walk per step); `stop`: end early once a step
// no longer lowers the error (SearchOptions::bounded: converged, or stationary at the largest damping).
double projected_lm(const Ctx& c, double* q, const double* p, const double* lo, const double* hi,
                    bool stop = false) noexcept {
    const int n = c.m.n;
    double r[3], J[12];
    double f = tip_jacobian(c.lim, n, q, p, r, J);
    double lam = kLmDampingStart;
    for (int it = 0; it < kLmSteps; ++it) {
        double g[4], A[16], rhs[4];
        bool active[4];
        for (int i = 0; i < n; ++i) {
            g[i] = J[0 * n + i] * r[0] + J[1 * n + i] * r[1] + J[2 * n + i] * r[2];
            active[i] = (q[i] <= lo[i] && g[i] > 0.0) || (q[i] >= hi[i] && g[i] < 0.0);
        }
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
                const double s = J[i] * J[j] + J[n + i] * J[n + j] + J[2 * n + i] * J[2 * n + j];
                A[i * n + j] = active[i] || active[j] ? 0.0 : s;
            }
        for (int i = 0; i < n; ++i) {
            A[i * n + i] = A[i * n + i] + (lam * (A[i * n + i] + kLmDiagFloor) + (active[i] ? 1.0 : 0.0));
            rhs[i] = active[i] ? 0.0 : g[i];
        }
        // A is the damped normal matrix (positive definite): every pivot is nonzero
        detail::solve_dense(A, rhs, n);
        double qn[4], rn[3], Jn[12];
        for (int i = 0; i < n; ++i) qn[i] = clip(q[i] + (-rhs[i]), lo[i], hi[i]);
        const double fn = tip_jacobian(c.lim, n, qn, p, rn, Jn);
        if (fn < f) {
            const bool stalled = f - fn <= 1e-12 * f + 1e-30;
            for (int i = 0; i < n; ++i) q[i] = qn[i];
            for (int k = 0; k < 3; ++k) r[k] = rn[k];
            for (int k = 0; k < 3 * n; ++k) J[k] = Jn[k];
            f = fn;
            lam = std::max(lam * kLmAccept, kLmDampingMin);
            if (stop && (stalled || f <= kExactCandidateMm * kExactCandidateMm * 1e-2)) break;
        } else {
            if (stop && lam >= kLmDampingMax) break;
            lam = std::min(lam * kLmReject, kLmDampingMax);
        }
    }
    return std::sqrt(f);
}

// search._nearest_inside_limits / limits.nearest_in_limits: the nearest point found inside the limits from the
// grid's LM_STARTS nearest points and the given starts (q, and for 2 links the closed-form nearest points).
void nearest_inside_limits(const Ctx& c, double* q) noexcept {
    const ShortModel& m = c.m;
    const ShortLimits& L = c.lim;
    const int n = m.n;
    double lo[4], hi[4];
    for (int i = 0; i < n; ++i) {
        const bool b = bounded(m, i);
        lo[i] = b ? m.lower[i] : -kInf;
        hi[i] = b ? m.upper[i] : kInf;
    }
    // the LM_STARTS grid points nearest to the target (a stable selection: ties by grid index)
    int best[kLmStarts];
    double bestd[kLmStarts];
    int have = 0;
    const double p[3] = {c.x, c.y, c.z};
    for (int g = 0; g < L.count; ++g) {
        const double* t = L.tip.data() + 3 * g;
        const double dx = t[0] - p[0], dy = t[1] - p[1], dz = t[2] - p[2];
        const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
        if (have == kLmStarts && !(d < bestd[kLmStarts - 1])) continue;
        int k = have < kLmStarts ? have++ : kLmStarts - 1;
        while (k > 0 && d < bestd[k - 1]) {
            bestd[k] = bestd[k - 1];
            best[k] = best[k - 1];
            --k;
        }
        bestd[k] = d;
        best[k] = g;
    }
    double starts[kLmStarts + 4][4];
    int S = 0;
    for (int k = 0; k < have; ++k, ++S)
        for (int i = 0; i < n; ++i) starts[S][i] = L.q[static_cast<std::size_t>(best[k]) * n + i];
    for (int i = 0; i < n; ++i) starts[S][i] = clip(q[i], lo[i], hi[i]);
    ++S;
    if (n == 2) {
        Nearest2 nr;
        exact::nearest2(m, c.x, c.y, c.z, c.t1_ref, nr);
        for (int k = 0; k < 3; ++k, ++S) {
            double qk[2];
            to_joint(m, nr.theta[k], qk);
            for (int i = 0; i < 2; ++i) starts[S][i] = clip(qk[i], lo[i], hi[i]);
        }
    }
    double best_err = kInf;
    double q_best[4] = {};
    for (int s = 0; s < S; ++s) {
        const double e = projected_lm(c, starts[s], p, lo, hi);
        if (s == 0 || e < best_err) {
            best_err = e;
            for (int i = 0; i < n; ++i) q_best[i] = starts[s][i];
        }
    }
    fit_into_limits(m, q_best, q);
}

// SearchOptions::bounded: projected LM steps from the reference (in the box of the limits) into q, their tip
// error (mm) returned: the answer where they reach the target, else the nearest point unless a candidate is exact.
double bounded_nearest(const Ctx& c, double* q) noexcept {
    const ShortModel& m = c.m;
    double lo[4] = {}, hi[4] = {}, x[4] = {};
    for (int i = 0; i < m.n; ++i) {
        const bool b = bounded(m, i);
        lo[i] = b ? m.lower[i] : -kInf;
        hi[i] = b ? m.upper[i] : kInf;
        double v;
        fit_joint(m, i, c.ref[i], v);
        x[i] = clip(v, lo[i], hi[i]);
    }
    const double p[3] = {c.x, c.y, c.z};
    const double err = projected_lm(c, x, p, lo, hi, /*stop=*/true);
    fit_into_limits(m, x, q);
    return err;
}

// Whether some theta1 of the feasible set (eq. 7) lies inside joint 1's limits (conservatively: every feasible
// segment in c = cos(theta1 - phi) and every feasible end point, as the theta1 intervals phi +- arccos(c),
// widened by 1e-9 rad).  False: the target has no solution inside the limits (no theta1 reaches it at all, or
// none inside joint 1's range).
bool theta1_meets_limits(const Ctx& c) noexcept {
    const ShortModel& m = c.m;
    FeasiblePoints fp;
    exact::feasible_points(m, c.x, c.y, c.z, fp);
    auto interval = [&](double ca, double cb) noexcept {  // c in [ca, cb]: theta1 = phi +- arccos(c)
        const double pa = std::acos(exact::detail::clip1(cb)), pb = std::acos(exact::detail::clip1(ca));
        return meets_joint1(m, fp.phi + pa, fp.phi + pb) || meets_joint1(m, fp.phi - pb, fp.phi - pa);
    };
    for (int k = 0; k < 8; ++k)
        if (fp.viol[k] <= c.tol && interval(fp.c[k], fp.c[k])) return true;
    for (int k = 0; k < 7; ++k)
        if (fp.viol[8 + k] <= c.tol && interval(fp.c[k], fp.c[k + 1])) return true;
    return false;
}

// SearchOptions::bounded for one target (the tracking loop's bounded work: no sampled search, no nearest-point
// grid, no recheck): a target outside the box of in-limit tips or whose feasible theta1 set misses joint 1's
// range gets the LM steps' nearest point; else stage 1, the LM steps from the reference, the existence candidates.
void bounded_rows(const Ctx& c, double* q) noexcept {
    const ShortModel& m = c.m;
    const double p[3] = {c.x, c.y, c.z};
    bool outside = false;
    for (int k = 0; k < 3; ++k)
        outside = outside || p[k] < c.lim.reach_lo[k] - c.tol || p[k] > c.lim.reach_hi[k] + c.tol;
    if (!outside) outside = !theta1_meets_limits(c);
    if (outside) {  // no solution inside the limits: the nearest point from the reference
        bounded_nearest(c, q);
    } else {
        const Stage1 s1 = stage1_closest(c);  // the reference's theta1 and one Gauss-Newton step
        if (s1.ok && s1.chosen.err <= c.exact_mm) {
            to_joint(m, s1.chosen.th, q);
        } else if (!(bounded_nearest(c, q) <= c.exact_mm)) {  // where the LM steps reach the target: the answer
            First f{};  // else the existence candidates, stage 1's choice among them
            f.cand = s1.chosen;
            f.found = false;
            f.todo = true;
            const Search s = extended_search(c, &f);
            if (s.found)
                for (int i = 0; i < m.n; ++i) q[i] = s.q[i];
        }
    }
    clip_limits(m, q);
}

// search._solve_rows for one target (within FAR_REACHES reaches)
void solve_rows(const Ctx& c0, double* q) {
    const ShortModel& m = c0.m;
    Ctx c = c0;
    c.fk_errors = false;
    c.w.t1_valid = false;  // (set by the extended search of this target)
    if (c.bounded) {
        bounded_rows(c, q);
        return;
    }
    const Search s = search(c);
    for (int i = 0; i < m.n; ++i) q[i] = s.q[i];
    if (s.unreached) nearest_reachable(c, q);
    if (m.binding && !s.found) nearest_inside_limits(c, q);
    if (!m.full_turn) clip_limits(m, q);
    bool found = s.found;
    recheck(c, q, found, s.unreached);
}

}  // namespace

ShortLimits make_short_limits(const Chain& chain, const ShortModel& m) {
    ShortLimits out;
    out.chain = chain;
    out.chain.base = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // targets are in the base frame
    for (std::size_t i = 0; i < chain.n() && i < 4; ++i) {
        out.cos_alpha[i] = std::cos(chain.alpha[i]);
        out.sin_alpha[i] = std::sin(chain.alpha[i]);
    }
    if (!m.binding) return out;
    const int n = m.n, G = n == 4 ? kGrid4 : kGrid2;
    double axes[4][kGrid2];
    for (int i = 0; i < n; ++i) {
        for (int k = 0; k < G; ++k) {
            if (bounded(m, i)) {
                // numpy.linspace(lo, hi, G): lo + k * step, the last value hi
                const double step = (m.upper[i] - m.lower[i]) / (G - 1);
                axes[i][k] = k == G - 1 ? m.upper[i] : m.lower[i] + k * step;
            } else {
                axes[i][k] = -kPi + kTwoPi * k / G;
            }
        }
    }
    int count = 1;
    for (int i = 0; i < n; ++i) count *= G;
    out.count = count;
    out.q.resize(static_cast<std::size_t>(count) * n);
    out.tip.resize(static_cast<std::size_t>(count) * 3);
    for (int g = 0; g < count; ++g) {
        int rest = g;
        double th[4];
        for (int i = n - 1; i >= 0; --i) {  // meshgrid "ij": the first joint varies slowest
            const double v = axes[i][rest % G];
            rest /= G;
            out.q[static_cast<std::size_t>(g) * n + i] = v;
        }
        for (int i = 0; i < n; ++i) th[i] = out.q[static_cast<std::size_t>(g) * n + i] + m.offset[i];
        const Vec3 t = fk_theta(m, th);
        out.tip[3 * static_cast<std::size_t>(g) + 0] = t.x;
        out.tip[3 * static_cast<std::size_t>(g) + 1] = t.y;
        out.tip[3 * static_cast<std::size_t>(g) + 2] = t.z;
    }
    // the box of every tip inside the limits: the grid's tips, widened by the most a tip moves from its nearest
    // node (joint i turns by at most half a spacing h_i / 2 and moves the tip by at most that times its reach
    // R_i = sum_{j >= i} |a_j|: |dp| <= sum_i h_i R_i / 2)
    double margin = 1e-9 * exact::detail::fmax(m.scale, 1.0);
    for (int i = 0; i < n; ++i) {
        const double h = bounded(m, i) ? (m.upper[i] - m.lower[i]) / (G - 1) : kTwoPi / G;
        double reach = 0.0;
        for (int j = i; j < n; ++j) reach += std::fabs(m.a[j]);
        margin += 0.5 * h * reach;
    }
    for (int k = 0; k < 3; ++k) {
        out.reach_lo[k] = kInf;
        out.reach_hi[k] = -kInf;
    }
    for (int g = 0; g < count; ++g)
        for (int k = 0; k < 3; ++k) {
            const double v = out.tip[3 * static_cast<std::size_t>(g) + k];
            out.reach_lo[k] = std::min(out.reach_lo[k], v - margin);
            out.reach_hi[k] = std::max(out.reach_hi[k], v + margin);
        }
    return out;
}

ShortAnswer solve_short_search(const ShortModel& m, const ShortLimits& lim, const double* target,
                               const double* reference, const SearchOptions& opt, SearchWork& work) noexcept {
    ShortAnswer ans;
    const double x = target[0], y = target[1], z = target[2];
    static const double kZeros[4] = {0.0, 0.0, 0.0, 0.0};
    const double* ref = reference != nullptr ? reference : kZeros;
    const double far = kFarReaches * exact::detail::fmax(m.scale, 1.0);
    const double big = exact::detail::fmax(exact::detail::fmax(std::fabs(x), std::fabs(y)), std::fabs(z));
    if (!(big <= far)) {
        // beyond FAR_REACHES reaches: the straight pose aimed at the target (search._aimed)
        double th[4] = {std::atan2(y, x), std::atan2(m.eps[0] * z, std::hypot(x, y)), 0.0, 0.0};
        to_joint(m, th, ans.q);
        if (m.binding) clip_limits(m, ans.q);
    } else {
        Ctx c{m,   lim, work, x, y, z, ref, {}, ref[0] + m.offset[0], m.n == 4 ? ref[2] + m.offset[2] : 0.0,
              opt.tol_mm, exact::detail::fmin(kExactCandidateMm, opt.tol_mm), opt.criterion, opt.samples,
              opt.tracking, false};
        for (int i = 0; i < m.n; ++i) c.shift[i] = m.offset[i] + ref[i];
        c.opt = &opt;
        c.bounded = opt.bounded && m.binding && m.n == 4 && opt.criterion == Criterion::Closest && opt.samples == 0;
        solve_rows(c, ans.q);
    }
    double th[4] = {};
    for (int i = 0; i < m.n; ++i) th[i] = ans.q[i] + m.offset[i];
    const Vec3 tip = fk_theta(m, th);
    ans.tip[0] = tip.x;
    ans.tip[1] = tip.y;
    ans.tip[2] = tip.z;
    const double e = distance3(tip, x, y, z);
    ans.error_mm = e;
    ans.status = e <= opt.tol_mm ? Status::Reached : Status::Unreachable;
    return ans;
}

void solve_short_search_batch(const ShortModel& m, const ShortLimits& lim, std::size_t count, const BatchIO& io,
                              const SearchOptions& opt, std::size_t threads) {
    const auto n = static_cast<std::size_t>(m.n);
    // one SearchWork per block of rows (each block is one thread's): row i is solved by exactly the one-target
    // function whatever the thread count
    parallel_ranges(count, threads, kMinSearchesPerThread, [&](std::size_t lo, std::size_t hi) {
        SearchWork work;
        for (std::size_t i = lo; i < hi; ++i) {
            const double* ref = io.reference + (io.ref_rows == 1 ? 0 : i * n);
            const ShortAnswer ans = solve_short_search(m, lim, io.targets + 3 * i, ref, opt, work);
            for (std::size_t j = 0; j < n; ++j) io.q[i * n + j] = ans.q[j];
            for (std::size_t j = 0; j < 3; ++j) io.tip[3 * i + j] = ans.tip[j];
            io.error_mm[i] = ans.error_mm;
            io.status[i] = static_cast<std::int8_t>(ans.status);
        }
    });
}

}  // namespace snakeik
