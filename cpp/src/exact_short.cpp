// The exact solver of the 2- and 4-link lead modules, criterion "closest" (docs/exact_solver.md,
// docs/tracking.md): the candidate search of Python's snakeik.ik.exact.search for one target.
//
// 4 links: stage 1 (theta1 of the reference and one Gauss-Newton step along theta1, eq. 9), the fold
// refinement where that step is not trusted, the projection onto the feasible theta1 set (eq. 7) where
// theta1 of the reference reaches nothing, the nearest member of the self-motion family (tracking), the
// nearest reachable point of unreachable targets (eq. 8') and a recheck by true tip errors.  2 links:
// theta1 = phi, phi + pi or the reference's, and the closed-form nearest point.
//
// Candidates are ranked in the order, and with the cost formulas, of the Python batch path, so that
// both choose the same member; no allocation (fixed-size arrays on the stack), no exception.
#include <cmath>
#include <cstring>
#include <limits>

#include "snakeik/exact_short.hpp"

#include "branch_inline.hpp"
#include "search_common.hpp"
#include "snakeik/exact_branch.hpp"

namespace snakeik {
namespace {

using exact::kExactCandidateMm;
using exact::kFarReaches;
using exact::kPi;
using exact::kTwoPi;
using exact::kUFreeMm;
using exact::Branches4;
using exact::CQuad;
using exact::FeasiblePoints;
using exact::Nearest2;
using exact::Nearest4;
using exact::RealRoots;
using exact::Roots;
using exact::RootTerms;
using exact::Step;
using exact::Vec3;
using exact::c_quadratics;
using exact::feasible_points;
using exact::k0;
using exact::nearest2;
using exact::real_roots;
using exact::violation_at_c;
// the hot kernels, inline (branch_inline.hpp: the same operations as the public functions)
using exact::detail::Eval4;
using exact::detail::eval4;
using exact::detail::eval4_gn_step;
using exact::detail::eval4_theta;
using exact::detail::fk_error;
using exact::detail::fk_theta;
using exact::detail::gn_step;
using exact::detail::gn_step_of;
using exact::detail::root_terms;
using exact::detail::roots;
using exact::detail::theta2;
using exact::detail::theta2_term;
using exact::detail::theta3;
using exact::detail::to_joint;
using exact::detail::violation;
using exact::detail::wrap_angle;
using exact::detail::clamp_step;
using exact::detail::distance3;
using exact::detail::fold_offset;
using exact::detail::kFoldCount;
using exact::detail::kFoldSteps;
using exact::detail::kFullTurnSlackRad;
using exact::detail::kGainMax;
using exact::detail::kNotExact;
using exact::detail::kNotExactSelect;
using exact::detail::kRefineMaxRad;
using exact::detail::kRefineMinSq;
using exact::detail::sq_dist;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kInvTwoPi = 1.0 / kTwoPi;

// --- constants of snakeik.ik.exact.model
constexpr double kTypedTwistTolRad = 1e-4;   // TYPED_TWIST_TOL_RAD
constexpr double kNominalCos = 1e-15;        // NOMINAL_COS
constexpr double kWideSlackRad = 1e-9;       // _WIDE_SLACK_RAD
constexpr double kTolFloorUlps = 32;         // TOL_FLOOR_ULPS
constexpr double kEqualLengthFraction = 1e-9;
constexpr double kLengthEpsMm = 1e-12;       // LENGTH_EPS_MM
constexpr double kMaxLengthMm = 1e20;        // MAX_LENGTH_MM

// --- constants of the nearest-member search (docs/tracking.md) and of snakeik.ik.exact.search
// The nearest member of the self-motion (docs/tracking.md)
constexpr double kNearestSkip = 1e-4;     // NEAREST_SKIP, rad
constexpr int kWindowSamples = 8;
constexpr double kChordRad = 0.002;
constexpr double kMinSpacingRad = 1e-9;
constexpr int kMaxEvals = 400;
constexpr int kPolishSteps = 8;
constexpr int kPolishHalvings = 6;

inline double clip1(double v) noexcept { return v < -1.0 ? -1.0 : (v > 1.0 ? 1.0 : v); }


// The squared wrapped joint distance: sum of wrap(q - ref)^2 from 0.0, in joint order.
inline double joint_sq(const double* q, const double* ref, int n) noexcept {
    double s = 0.0;
    for (int i = 0; i < n; ++i) {
        const double d = wrap_angle(q[i] - ref[i]);
        s += d * d;
    }
    return s;
}


// One candidate: DH angles and its error measure (violation measure, or the true tip error), mm.  No member
// initializers: the candidate arrays below are written before they are read.
struct Cand {
    double th[4];
    double err;
};

// One target of a 4-link search.
struct Ctx {
    const ShortModel& m;
    double x, y, z;
    const double* ref;  // joint space (4)
    double shift[4];    // reference + offsets (DH)
    double t1_ref, t3_ref;
    double tol, exact_mm;
    bool fk_errors;
    // cos and sin of theta1 values the search evaluated (stage 1's two, the extended one): the answer's tip
    // reuses them where its theta1 is one of these, bit for bit
    struct SinCos {
        double t, c, s;
        bool set;
    };
    mutable SinCos memo[3];
    void remember(int slot, double t, double cs, double sn) const noexcept { memo[slot] = {t, cs, sn, true}; }
};

inline double err_of(const Ctx& c, const double* th, double viol) noexcept {
    return c.fk_errors ? fk_error(c.m, th, c.x, c.y, c.z) : viol;
}

// The same double, bit for bit (t1 + 0.0 is not t1 where t1 = -0.0).
inline bool same_bits(double a, double b) noexcept { return std::memcmp(&a, &b, sizeof(double)) == 0; }

// The four branches at t1 as candidates (search._branches_with_error); `e` receives their terms.
inline void cands_at(const Ctx& c, double t1, Cand* out, Eval4& e) noexcept {
    eval4(c.m, t1, c.x, c.y, c.z, &c.t3_ref, e);
    for (int j = 0; j < 4; ++j) {
        eval4_theta(e, t1, j, out[j].th);
        out[j].err = err_of(c, out[j].th, e.viol[j / 2]);
    }
}
inline void cands_at(const Ctx& c, double t1, Cand* out) noexcept {
    Eval4 e;
    cands_at(c, t1, out, e);
}

// cands_at for candidates that only `select` ranks (it skips those not within tol): where neither root is within
// tol by violation (the first search), the four are not within tol whatever their angles, so these are not
// computed (th = (t1, 0, 0, 0); such a candidate is never selected while another one is, and select's
// fallback, index 0, is never one of these).  Returns whether `e` holds the angles.
inline bool cands_for_select(const Ctx& c, double t1, Cand* out, Eval4& e) noexcept {
    eval4_roots(c.m, t1, c.x, c.y, c.z, e);
    if (!c.fk_errors && !(e.viol[0] <= c.tol) && !(e.viol[1] <= c.tol)) {
        for (int j = 0; j < 4; ++j) {
            out[j].th[0] = t1;
            out[j].th[1] = out[j].th[2] = out[j].th[3] = 0.0;
            out[j].err = e.viol[j / 2];
        }
        return false;
    }
    eval4_angles(c.m, &c.t3_ref, e);
    for (int j = 0; j < 4; ++j) {
        eval4_theta(e, t1, j, out[j].th);
        out[j].err = err_of(c, out[j].th, e.viol[j / 2]);
    }
    return true;
}

// Branch j at t1 as a candidate (batch.branch4_one), with the terms of its Gauss-Newton step.
struct One4 {
    Cand cand;
    Roots r;
    RootTerms t;
    double u, s4;
    double c1, s1;  // cos(t1), sin(t1)
};
inline void one_at(const Ctx& c, double t1, int j, One4& o) noexcept {
    o.c1 = std::cos(t1);
    o.s1 = std::sin(t1);
    o.r = exact::detail::roots_only_cs(c.m, c.x, c.y, c.z, o.c1, o.s1);
    o.r.at_q = std::atan2(o.r.qy, o.r.qx);
    o.u = j < 2 ? o.r.u1 : o.r.u2;
    o.t = root_terms(c.m, o.r.K, o.u);
    o.s4 = j % 2 == 0 ? o.t.s4 : -o.t.s4;
    const double viol = violation(c.m, o.u, o.r.miss);
    o.cand.th[0] = t1;
    o.cand.th[1] = theta2(c.m, o.r.at_q, o.s4, o.t.wx);
    o.cand.th[2] = theta3(c.m, o.r.qz, o.u, o.t.uc3, &c.t3_ref);
    o.cand.th[3] = std::atan2(o.s4, o.t.c4);
    o.cand.err = err_of(c, o.cand.th, viol);
}
// branch_gn_step of the branch of a One4 at its theta1 (theta3 by atan2 where the candidate took t3_ref).
inline Step one_gn_step(const Ctx& c, const One4& o) noexcept {
    double th[4] = {o.cand.th[0], o.cand.th[1], o.cand.th[2], o.cand.th[3]};
    if (std::fabs(o.u) <= kUFreeMm) th[2] = theta3(c.m, o.r.qz, o.u, o.t.uc3, nullptr);
    return gn_step_of(c.m, o.r, o.u, o.t, o.s4, th, c.shift);
}

// search._select, criterion "closest" on full-turn ranges: the first candidate of least cost
// sqrt(sq_dist) (+1e12 when not exact; inf when not within tol).
int select(const Ctx& c, const Cand* cand, int count) noexcept {
    int best = 0;
    double best_cost = kInf;
    for (int k = 0; k < count; ++k) {
        const double e = cand[k].err;
        if (!(e <= c.tol)) continue;
        double cost = std::sqrt(sq_dist(cand[k].th, c.shift, 4));
        if (!(e <= c.exact_mm)) cost = cost + kNotExactSelect;
        if (cost < best_cost) {
            best_cost = cost;
            best = k;
        }
    }
    return best;
}

// search._Stage1
struct Stage1 {
    Cand chosen;
    bool ok = false, past_end = false, fast_turn = false, step_rejected = false;
};

// Stage 1 from the four branches at theta1_ref (`e`, evaluated with their angles).
Stage1 stage1_closest(const Ctx& c, const Eval4& e) noexcept {
    c.remember(0, c.t1_ref, e.c1, e.s1);
    Cand cand[5];
    for (int j = 0; j < 4; ++j) {
        eval4_theta(e, c.t1_ref, j, cand[j].th);
        cand[j].err = err_of(c, cand[j].th, e.viol[j / 2]);
    }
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
        } else if (cand[j].err > c.exact_mm && d_all[j] < near) {
            near = d_all[j];
        }
    }
    // the step of branch j_exact at theta1_ref, from the branches' own terms
    const Step st = eval4_gn_step(c.m, e, c.t1_ref, j_exact, c.shift);
    double delta = clamp_step(st.step);
    if (!std::isfinite(d_best)) delta = 0.0;  // no exact branch at theta1_ref: no step
    const double t1 = c.t1_ref + delta;
    if (same_bits(t1, c.t1_ref)) {
        cand[4] = cand[j_exact];  // no step: the branch itself
    } else {
        One4 o;
        one_at(c, t1, j_exact, o);
        cand[4] = o.cand;
        c.remember(1, t1, o.c1, o.s1);
    }
    d_all[4] = sq_dist(cand[4].th, c.shift, 4);
    int chosen = 0;
    double best = kInf;
    for (int k = 0; k < 5; ++k) {
        if (!(cand[k].err <= c.tol)) continue;
        const double cost = cand[k].err <= c.exact_mm ? d_all[k] : d_all[k] + kNotExact;
        if (cost < best) {
            best = cost;
            chosen = k;
        }
    }
    Stage1 s;
    s.chosen = cand[chosen];
    s.ok = std::isfinite(best);
    const double d_chosen = d_all[chosen];
    s.fast_turn = st.gain > kGainMax && d_chosen > kRefineMinSq;
    s.step_rejected = delta != 0.0 && !(cand[4].err <= c.tol);
    s.past_end = near < d_chosen;
    return s;
}

// search._fold_refine: the branches at FOLD_OFFSETS from the choice, then FOLD_STEPS Gauss-Newton steps.
Cand fold_refine(const Ctx& c, const Cand& best) noexcept {
    Cand cand[1 + 4 * kFoldCount];
    Eval4 ev[kFoldCount];
    cand[0] = best;
    for (int i = 0; i < kFoldCount; ++i) cands_for_select(c, best.th[0] + fold_offset(i), cand + 1 + 4 * i, ev[i]);
    const int j = select(c, cand, 1 + 4 * kFoldCount);  // j > 0: within tol, so ev[(j - 1) / 4] has its angles
    Cand cur = cand[j];
    // column 0 (the choice itself) takes no step: its stepped candidate has error inf, so it stays
    if (j == 0) return cur;
    const int bj = (j - 1) % 4;  // branch of the choice
    Step st = eval4_gn_step(c.m, ev[(j - 1) / 4], cur.th[0], bj, c.shift);
    for (int s = 0; s < kFoldSteps; ++s) {
        One4 o;
        one_at(c, cur.th[0] + clamp_step(st.step), bj, o);
        const Cand pair[2] = {cur, o.cand};
        if (select(c, pair, 2) == 0) break;  // cur stays, so every later step repeats this one
        cur = o.cand;
        if (s + 1 < kFoldSteps) st = one_gn_step(c, o);
    }
    return cur;
}

// search._refine_near_end: every exact end point of the feasible set where a branch ends just past
// theta1 of the reference, then the fold refinement.
Cand refine_near_end(const Ctx& c, const Stage1& s1) noexcept {
    // no branch ends past theta1_ref: every end-point candidate has error inf and the choice stays
    if (!s1.past_end) return fold_refine(c, s1.chosen);
    Cand cand[1 + 4 * 31];
    cand[0] = s1.chosen;
    FeasiblePoints fp;
    feasible_points(c.m, c.x, c.y, c.z, fp);
    double t1s[31];
    t1s[0] = c.t1_ref;
    for (int k = 0; k < 15; ++k) {
        const double psi = std::acos(clip1(fp.c[k]));
        t1s[1 + k] = fp.phi + psi;
        t1s[16 + k] = fp.phi - psi;
    }
    for (int i = 0; i < 31; ++i) {
        Eval4 e;
        cands_for_select(c, t1s[i], cand + 1 + 4 * i, e);
    }
    return fold_refine(c, cand[select(c, cand, 1 + 4 * 31)]);
}

// The feasible theta1 nearest to theta1 of the reference (search._extended_theta1, nearest_only); r and phi
// receive hypot(x, y) and atan2(y, x).
double nearest_theta1(const Ctx& c, double& r, double& phi) noexcept {
    FeasiblePoints fp;
    r = std::hypot(c.x, c.y);
    phi = std::atan2(c.y, c.x);
    exact::detail::feasible_points_at(c.m, c.x, c.y, c.z, r, phi, fp);
    const double psi_ref = wrap_angle(c.t1_ref - fp.phi);
    const double apsi = std::fabs(psi_ref);
    const double exact_c = c.exact_mm;  // min(EXACT_CANDIDATE_MM, thr) with thr = tol
    double best_gap = kInf, best_psi = 0.0;
    bool have = false;
    for (int k = 0; k < 15; ++k) {
        const bool exact = fp.viol[k] <= exact_c;
        if (!exact && !(fp.viol[k] <= c.tol)) continue;  // gap inf: never taken
        const double psi = std::acos(clip1(fp.c[k]));
        double gap = std::fabs(psi - apsi);
        if (!exact) gap = gap + 10.0;
        if (gap < best_gap) {
            best_gap = gap;
            best_psi = psi;
            have = true;
        }
    }
    if (!have) best_psi = std::acos(clip1(fp.c[0]));
    return fp.phi + (psi_ref < 0 ? -best_psi : best_psi);
}

// search._Search for one target.
struct Search {
    double q[4] = {};
    bool found = false, unreached = false;
    bool flagged = true;  // stage 1's flag (the local answer is not trusted as the nearest member)
    double r = 0, phi = 0;  // hypot(x, y), atan2(y, x): set with unreached (by the extended candidates)
};

// The extended candidates of search4 where stage 1 found no exact branch: `first` (stage 1's choice) and the
// branches at the nearest feasible theta1.
void extended(const Ctx& c, const Cand& first, Search& out) noexcept {
    Cand cand[5];
    cand[0] = first;
    const double t1 = nearest_theta1(c, out.r, out.phi);
    Eval4 e;
    eval4_roots(c.m, t1, c.x, c.y, c.z, e);
    c.remember(2, t1, e.c1, e.s1);
    if (!c.fk_errors && !(first.err <= c.tol) && !(e.viol[0] <= c.tol) && !(e.viol[1] <= c.tol)) {
        // no candidate within tol: select takes the first, the target is unreached (its angles are not needed)
        to_joint(c.m, first.th, out.q);
        out.found = false;
        out.unreached = true;
        return;
    }
    eval4_angles(c.m, &c.t3_ref, e);
    for (int j = 0; j < 4; ++j) {
        eval4_theta(e, t1, j, cand[1 + j].th);
        cand[1 + j].err = err_of(c, cand[1 + j].th, e.viol[j / 2]);
    }
    const int j = select(c, cand, 5);
    to_joint(c.m, cand[j].th, out.q);
    out.found = cand[j].err <= c.tol;
    bool kin_any = false;
    for (const Cand& k : cand) kin_any = kin_any || k.err <= c.tol;
    out.unreached = !out.found && !kin_any;
}

Search search4(const Ctx& c) noexcept {
    Search out;
    Eval4 e;
    eval4_roots(c.m, c.t1_ref, c.x, c.y, c.z, e);
    if (!c.fk_errors && !(e.viol[0] <= c.tol) && !(e.viol[1] <= c.tol)) {
        // No branch at theta1_ref within tol (violation measure): stage 1 finds nothing and takes branch 0 at
        // theta1_ref, which the extended candidates keep only where none of them is within tol either: then the
        // target is unreached and solve4 answers the nearest reachable point.  So its angles are not needed.
        Cand none;
        for (double& v : none.th) v = 0.0;
        none.err = kInf;
        extended(c, none, out);
        return out;
    }
    eval4_angles(c.m, &c.t3_ref, e);
    const Stage1 s1 = stage1_closest(c, e);
    const bool found = s1.ok && s1.chosen.err <= c.exact_mm;
    out.flagged = !found || s1.past_end || s1.fast_turn || s1.step_rejected;
    if (found) {
        const Cand q = (s1.past_end || s1.fast_turn) ? refine_near_end(c, s1) : s1.chosen;
        to_joint(c.m, q.th, out.q);
        out.found = true;
        return out;
    }
    extended(c, s1.chosen, out);
    return out;
}

// ----------------------------------------------------------------------------- the nearest member
bool near_singular(const ShortModel& m, double t4) noexcept {
    if (m.L < 0.0) return true;
    const double w0 = std::fabs(wrap_angle(t4));
    if (w0 < kNearestRadius || kPi - w0 < kNearestRadius) return true;
    const double cc = -m.a[2] / m.a[3];
    return -1.0 <= cc && cc <= 1.0 && std::fabs(w0 - std::acos(cc)) < kNearestRadius;
}

// Whether the local answer needs the nearest-member search: 0 keep, 1 polish, 2 search the window.
int needs_nearest(const ShortModel& m, double cost, bool flagged, double gap_mm) noexcept {
    if (!(kNearestSkip * kNearestSkip < cost && cost < kNotExact)) return 0;
    if (gap_mm >= m.lipschitz_mm * exact::detail::fmin(std::sqrt(cost), kNearestRadius)) return 0;
    return (flagged || cost > kNearestRadius * kNearestRadius) ? 2 : 1;
}

// One theta1 sample of the window: the four branches (larger root first), their costs.
// (No member initializers: members() writes every field, and the window keeps hundreds of these.)
struct Sample {
    double t;
    double viol[4], t2[4], t3[4], t4[4];
    bool swapped;
    double dist[4];
};

struct Member {
    const ShortModel& m;
    double x, y, z;
    const double* shift;
    double exact_mm, tol;
    double cost;
    double best[4];
    double best_t1 = std::numeric_limits<double>::quiet_NaN();
    int best_j = -1;

    void members(double t1, Sample& s) const noexcept {  // the family's members at t1 and their distances
        const Roots r = roots(m, x, y, z, t1);
        s.t = t1;
        s.swapped = r.u2 > r.u1;
        const double d1 = wrap_angle(t1 - shift[0]);
        const double base = d1 * d1;
        for (int k = 0; k < 2; ++k) {
            const double u = (k == 0) != s.swapped ? r.u1 : r.u2;
            const RootTerms rt = root_terms(m, r.K, u);
            const double t3 = theta3(m, r.qz, u, rt.uc3, &shift[2]);
            const double viol = violation(m, u, r.miss);
            // the two signs of sin(theta4) share their atan2 calls (atan2 is odd in y: branch_inline.hpp)
            const double A = theta2_term(m, rt.s4, rt.wx), B = std::atan2(rt.s4, rt.c4);
            for (int sgn = 0; sgn < 2; ++sgn) {
                const int j = 2 * k + sgn;
                s.viol[j] = viol;
                s.t2[j] = sgn == 0 ? r.at_q - A : r.at_q - (-A);
                s.t3[j] = t3;
                s.t4[j] = sgn == 0 ? B : -B;
                if (viol > tol) {
                    s.dist[j] = kInf;
                    continue;
                }
                const double d2 = wrap_angle(s.t2[j] - shift[1]), d3 = wrap_angle(s.t3[j] - shift[2]),
                             d4 = wrap_angle(s.t4[j] - shift[3]);
                const double cj = base + d2 * d2 + d3 * d3 + d4 * d4;
                s.dist[j] = viol > exact_mm ? cj + kNotExact : cj;
            }
        }
    }

    void joints(double t1, double t2, double t3, double t4, double* q) const noexcept {
        const double th[4] = {t1, t2, t3, t4};
        to_joint(m, th, q);
    }

    void take(const Sample& s) noexcept {
        for (int j = 0; j < 4; ++j) {
            if (s.dist[j] < cost) {
                cost = s.dist[j];
                best_t1 = s.t;
                best_j = s.swapped ? (j ^ 2) : j;  // as _branch_one labels it
                joints(s.t, s.t2[j], s.t3[j], s.t4[j], best);
            }
        }
    }

    // A lower bound of the distance between two samples, -1 when they need no bisection.
    static double bound(const Sample& a, const Sample& b) noexcept {
        if (b.t - a.t <= kMinSpacingRad) return -1.0;
        double lb = kInf;
        for (int j = 0; j < 4; ++j) {
            if (a.dist[j] == kInf || b.dist[j] == kInf) continue;
            const double e1 = a.t - b.t, e2 = wrap_angle(a.t2[j] - b.t2[j]), e3 = wrap_angle(a.t3[j] - b.t3[j]),
                         e4 = wrap_angle(a.t4[j] - b.t4[j]);
            const double chord = std::sqrt(e1 * e1 + e2 * e2 + e3 * e3 + e4 * e4);
            if (chord > kChordRad) lb = exact::detail::fmin(lb, std::sqrt(exact::detail::fmin(a.dist[j], b.dist[j])) - 0.75 * chord);
        }
        return lb == kInf ? -1.0 : exact::detail::fmax(lb, 0.0);
    }

    // One branch at a theta1: (cost, q, viol, step).
    // (with the terms of the step: step_of(o) is o.step of want_step, computed where it is used)
    struct One {
        double cost, q[4], viol, step;
        Roots r;
        RootTerms rt;
        double u, s4;
    };
    One branch_one(double t1, int j, bool want_step) const noexcept {
        One o;
        o.r = roots(m, x, y, z, t1);
        o.u = j < 2 ? o.r.u1 : o.r.u2;
        o.rt = root_terms(m, o.r.K, o.u);
        const double t3 = theta3(m, o.r.qz, o.u, o.rt.uc3, &shift[2]);
        o.viol = violation(m, o.u, o.r.miss);
        o.s4 = j % 2 ? -o.rt.s4 : o.rt.s4;
        const double t2 = theta2(m, o.r.at_q, o.s4, o.rt.wx);
        const double t4 = std::atan2(o.s4, o.rt.c4);
        const double d1 = wrap_angle(t1 - shift[0]), d2 = wrap_angle(t2 - shift[1]), d3 = wrap_angle(t3 - shift[2]),
                     d4 = wrap_angle(t4 - shift[3]);
        joints(t1, t2, t3, t4, o.q);
        o.step = want_step && o.viol <= exact_mm ? step_of(o) : 0.0;
        o.cost = d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4;
        return o;
    }
    double step_of(const One& o) const noexcept {
        double e[4];
        for (int i = 0; i < 4; ++i) e[i] = wrap_angle(o.q[i] - (shift[i] - m.offset[i]));
        return clamp_step(
            gn_step(m, o.r.qx, o.r.qy, o.r.qz, o.r.K, o.u, o.rt.c4, o.s4, o.rt.uc3, e[0], e[1], e[2], e[3]).step);
    }
};

// The feasible theta1 (DH) inside [lo, hi], closed intervals; returns the count.
constexpr int kMaxPieces = 64;
int theta1_pieces(const ShortModel& m, double x, double y, double z, double lo, double hi, double tol,
                  double (*out)[2]) noexcept {
    const double r = std::hypot(x, y);
    const double K0 = k0(m, x * x + y * y + z * z);
    if (r <= 0.0) {
        if (violation_at_c(m, 1.0, r, K0) <= tol) {
            out[0][0] = lo;
            out[0][1] = hi;
            return 1;
        }
        return 0;
    }
    double bp[8];
    int nb = 0;
    bp[nb++] = -1.0;
    bp[nb++] = 1.0;
    CQuad qs[3];
    c_quadratics(m, r, K0, qs);
    for (const CQuad& q : qs) {
        const RealRoots rr = real_roots(q.a, q.b, q.c);
        const double v[2] = {rr.r1, rr.r2};
        for (int i = 0; i < rr.count; ++i) {
            if (-1.0 < v[i] && v[i] < 1.0) bp[nb++] = v[i];
        }
    }
    for (int i = 1; i < nb; ++i) {  // sorted(set(bp))
        const double v = bp[i];
        int k = i - 1;
        while (k >= 0 && bp[k] > v) {
            bp[k + 1] = bp[k];
            --k;
        }
        bp[k + 1] = v;
    }
    int nu = 0;
    for (int i = 0; i < nb; ++i) {
        if (nu == 0 || bp[i] != bp[nu - 1]) bp[nu++] = bp[i];
    }
    double cint[8][2];
    int nc = 0;
    bool open = false;
    double start = 0.0;
    for (int k = 0; k < nu; ++k) {
        const double c = bp[k];
        const bool pt_ok = violation_at_c(m, c, r, K0) <= tol;
        const bool seg_ok = k + 1 < nu && violation_at_c(m, 0.5 * (c + bp[k + 1]), r, K0) <= tol;
        if (pt_ok && !open) {
            start = c;
            open = true;
        }
        if (pt_ok && seg_ok) continue;
        if (open) {
            cint[nc][0] = start;
            cint[nc][1] = c;
            ++nc;
            open = false;
        }
    }
    const double phi = std::atan2(y, x);
    int n = 0;
    for (int i = 0; i < nc; ++i) {
        for (int k = 0; k + 1 < nu; ++k) {  // every breakpoint is a piece boundary
            const double ca = exact::detail::fmax(bp[k], cint[i][0]), cb = exact::detail::fmin(bp[k + 1], cint[i][1]);
            if (!(ca <= cb)) continue;
            const double pa = std::acos(exact::detail::fmin(cb, 1.0)), pb = std::acos(exact::detail::fmax(ca, -1.0));
            const double ab[2][2] = {{pa, pb}, {-pb, -pa}};
            for (const auto& e : ab) {
                const double mid = phi + 0.5 * (e[0] + e[1]);
                const double k0i = std::nearbyint((0.5 * (lo + hi) - mid) / kTwoPi);
                for (int dk = -1; dk <= 1; ++dk) {
                    const double s = phi + (k0i + dk) * kTwoPi;
                    const double A = exact::detail::fmax(lo, s + e[0]), B = exact::detail::fmin(hi, s + e[1]);
                    if (A <= B && n < kMaxPieces) {
                        out[n][0] = A;
                        out[n][1] = B;
                        ++n;
                    }
                }
            }
        }
    }
    for (int i = 1; i < n; ++i) {  // sorted by (A, B)
        const double a = out[i][0], b = out[i][1];
        int k = i - 1;
        while (k >= 0 && (out[k][0] > a || (out[k][0] == a && out[k][1] > b))) {
            out[k + 1][0] = out[k][0];
            out[k + 1][1] = out[k][1];
            --k;
        }
        out[k + 1][0] = a;
        out[k + 1][1] = b;
    }
    return n;
}

// A priority queue of sample pairs keyed by (lower bound, insertion tick), fixed capacity.
// At most max(initial samples, _MAX_EVALS) samples (the window holds <= ~80) and 2 pushes per bisection.
constexpr int kMaxSamples = 416;
constexpr int kMaxHeap = 1024;
struct PairHeap {
    struct Entry {
        double lb;
        int tick, a, b;
    };
    Entry e[kMaxHeap];
    int n = 0;
    static bool less(const Entry& p, const Entry& q) noexcept { return p.lb < q.lb || (p.lb == q.lb && p.tick < q.tick); }
    bool push(const Entry& v) noexcept {
        if (n >= kMaxHeap) return false;
        int i = n++;
        e[i] = v;
        while (i > 0) {
            const int p = (i - 1) / 2;
            if (!less(e[i], e[p])) break;
            const Entry t = e[i];
            e[i] = e[p];
            e[p] = t;
            i = p;
        }
        return true;
    }
    Entry pop() noexcept {
        const Entry top = e[0];
        e[0] = e[--n];
        int i = 0;
        for (;;) {
            const int l = 2 * i + 1, r = l + 1;
            int s = i;
            if (l < n && less(e[l], e[s])) s = l;
            if (r < n && less(e[r], e[s])) s = r;
            if (s == i) break;
            const Entry t = e[i];
            e[i] = e[s];
            e[s] = t;
            i = s;
        }
        return top;
    }
};

// The member of the self-motion family nearest to the reference, from `q`
// (joint angles, updated in place) at squared distance `cost`.
void nearest_member(const ShortModel& m, double x, double y, double z, const double* shift, double* q, double cost,
                    double exact_mm, double tol, bool window) noexcept {
    if (!(kNearestSkip * kNearestSkip < cost && cost < kNotExact)) return;
    Member mb{m, x, y, z, shift, exact_mm, tol, cost, {q[0], q[1], q[2], q[3]}};
    const double d0 = std::sqrt(cost);
    const double R = exact::detail::fmin(std::ldexp(1.0, static_cast<int>(std::ceil(std::log2(d0)))), kNearestRadius);
    const double t1r = shift[0];
    double pieces[kMaxPieces][2];
    const int np = window ? theta1_pieces(m, x, y, z, t1r - R, t1r + R, tol, pieces) : 0;
    const double h = R / kWindowSamples;
    int evals = 0;
    static_assert(sizeof(Sample) * kMaxSamples < 200000, "stack use of the window search");
    Sample pool[kMaxSamples];
    int used = 0;
    PairHeap heap;
    int tick = 0;
    for (int p = 0; p < np; ++p) {
        const double A = pieces[p][0], B = pieces[p][1];
        // the sorted set {A, B, t1r + k h strictly inside}
        double ts[2 + 2 * kWindowSamples + 3];
        int nt = 0;
        ts[nt++] = A;
        const double klo = std::ceil((A - t1r) / h), khi = std::floor((B - t1r) / h);
        for (double k = klo; k <= khi && nt < 2 * kWindowSamples + 4; k += 1.0) {
            const double t = t1r + k * h;
            if (A < t && t < B) ts[nt++] = t;
        }
        if (B != A) ts[nt++] = B;
        // (t1r + k h increases with k; A and B bound it)
        const int first = used;
        for (int i = 0; i < nt && used < kMaxSamples; ++i) {
            mb.members(ts[i], pool[used]);
            mb.take(pool[used]);
            ++used;
        }
        evals += nt;
        for (int k = first; k + 1 < used; ++k) {
            const double lb = Member::bound(pool[k], pool[k + 1]);
            if (0.0 <= lb && lb < R) heap.push({lb, ++tick, k, k + 1});
        }
    }
    // bisect the pairs that might hold a nearer member, most promising first
    while (heap.n > 0 && evals < kMaxEvals && used < kMaxSamples) {
        const PairHeap::Entry top = heap.pop();
        if (top.lb >= R || top.lb * top.lb >= mb.cost) break;
        const double tm = 0.5 * (pool[top.a].t + pool[top.b].t);
        const int mid = used++;
        mb.members(tm, pool[mid]);
        mb.take(pool[mid]);
        ++evals;
        const int pa[2] = {top.a, mid}, pb[2] = {mid, top.b};
        for (int k = 0; k < 2; ++k) {
            const double lb2 = Member::bound(pool[pa[k]], pool[pb[k]]);
            if (0.0 <= lb2 && lb2 < R && lb2 * lb2 < mb.cost) heap.push({lb2, ++tick, pa[k], pb[k]});
        }
    }
    if (mb.best_j < 0) {  // no sample beats the choice: polish the choice itself, on its own branch
        mb.best_t1 = mb.best[0] + m.offset[0];
        Sample s;
        mb.members(mb.best_t1, s);
        for (int j = 0; j < 4; ++j) {
            double qj[4];
            mb.joints(mb.best_t1, s.t2[j], s.t3[j], s.t4[j], qj);
            if (s.viol[j] <= exact_mm && joint_sq(qj, mb.best, 4) <= 1e-18) {
                mb.best_j = s.swapped ? (j ^ 2) : j;
                break;
            }
        }
        if (mb.best_j < 0) {
            for (int i = 0; i < 4; ++i) q[i] = mb.best[i];
            return;
        }
    }
    double t_best = mb.best_t1;
    double step = mb.branch_one(t_best, mb.best_j, true).step;
    for (int it = 0; it < kPolishSteps; ++it) {
        if (!(std::fabs(step) > 1e-12)) break;  // converged (or no step at a fold)
        bool moved = false;
        double gained = 0.0;
        for (int hv = 0; hv < kPolishHalvings; ++hv) {  // a step past a fold or too long: halve it
            const Member::One o = mb.branch_one(t_best + step, mb.best_j, false);
            if (o.viol <= exact_mm && o.cost < mb.cost) {
                gained = mb.cost - o.cost;
                for (int i = 0; i < 4; ++i) mb.best[i] = o.q[i];
                mb.cost = o.cost;
                t_best = t_best + step;
                moved = true;
                step = mb.step_of(o);  // the step of a taken candidate (viol <= exact_mm)
                break;
            }
            step *= 0.5;
        }
        if (!moved || gained <= 1e-15 * mb.cost) break;
    }
    for (int i = 0; i < 4; ++i) q[i] = mb.best[i];
}

// search._nearest_members for one target found by the search (tracking).
void nearest_members(const Ctx& c, Search& s) noexcept {
    const ShortModel& m = c.m;
    double cost = 0.0;
    {
        double d[4];
        for (int i = 0; i < 4; ++i) d[i] = wrap_angle(s.q[i] - c.ref[i]);
        cost = (d[0] * d[0] + d[2] * d[2]) + (d[1] * d[1] + d[3] * d[3]);  // as numpy's einsum sums a row
    }
    if (!(s.found && cost > kNearestSkip * kNearestSkip)) return;
    const Vec3 tip_ref = fk_theta(m, c.shift);
    const double gap = distance3(tip_ref, c.x, c.y, c.z);
    const double lim = m.lipschitz_mm * exact::detail::fmin(std::sqrt(cost), kNearestRadius);
    if (!(gap < lim * (1.0 + 1e-9) + 1e-12)) return;
    const double cq = joint_sq(s.q, c.ref, 4);
    const bool flag = s.flagged || near_singular(m, c.shift[3]) || near_singular(m, s.q[3] + m.offset[3]);
    const int how = needs_nearest(m, cq, flag, gap);
    if (how) nearest_member(m, c.x, c.y, c.z, c.shift, s.q, cq, c.exact_mm, c.tol, how == 2);
}

// ----------------------------------------------------------------------------- the two solvers
// fk_theta(th) of a 4-link answer, with cos and sin of th[0] from the search where it evaluated that theta1.
Vec3 tip_of(const Ctx& c, const double* th) noexcept {
    for (const Ctx::SinCos& e : c.memo) {
        if (e.set && same_bits(e.t, th[0]))
            return exact::detail::tip4(c.m, e.c, e.s, std::cos(th[1]), std::sin(th[1]), std::cos(th[2]),
                                       std::sin(th[2]), std::cos(th[3]), std::sin(th[3]));
    }
    return fk_theta(c.m, th);
}

// A lower bound (mm) of the distance from (x, y, z) to every tip of the nominal 4-link module, less a slack for
// rounding.  The tip lies within [rho_min, a2 + a3 + a4] of O1 = (a1 cos theta1, a1 sin theta1, 0): |tip - O1|^2
// = a2^2 + a3^2 + a4^2 + 2 a2 u cos(theta3) + 2 a3 a4 cos(theta4) with u = a3 + a4 cos(theta4), extreme at
// cos(theta4) = +-1, cos(theta3) = -+sign(u); and |p - O1| lies within [hypot(r - a1, z), hypot(r + a1, z)].
// r = hypot(x, y).
double unreachable_by(const ShortModel& m, double x, double y, double z, double r) noexcept {
    const double a1 = m.a[0], a2 = m.a[1], a3 = m.a[2], a4 = m.a[3];
    const double outer = std::hypot(r - a1, z) - (a2 + a3 + a4);
    const double rho_min = exact::detail::fmin(std::fabs(a2 - a3 - a4), std::fabs(a2 - std::fabs(a3 - a4)));
    const double inner = rho_min - std::hypot(r + a1, z);
    const double big = exact::detail::fmax(exact::detail::fmax(std::fabs(x), std::fabs(y)), std::fabs(z));
    const double slack = 1e-9 * exact::detail::fmax(m.scale, 1.0) + 1e-12 * big;  // rounding: ~1e-15 of these
    return exact::detail::fmax(outer, inner) - slack;
}

// solve4's answer q (joint angles) and, where `tip_valid`, its tip fk_theta(q + offset).
bool solve4(const ShortModel& m, double x, double y, double z, const double* ref, const ClosestOptions& opt,
            double* q, Vec3& tip_out) noexcept {
    Ctx c{m, x, y, z, ref, {}, 0.0, 0.0, opt.tol_mm, exact::detail::fmin(kExactCandidateMm, opt.tol_mm), false, {}};
    for (int i = 0; i < 4; ++i) c.shift[i] = m.offset[i] + ref[i];
    c.t1_ref = ref[0] + m.offset[0];
    c.t3_ref = ref[2] + m.offset[2];
    Search s = search4(c);
    if (opt.tracking) nearest_members(c, s);
    if (s.unreached) {
        double cs1[2];
        const Nearest4 nr = exact::detail::nearest4_at(m, x, y, z, s.r, s.phi, c.t1_ref, cs1);
        c.remember(2, nr.theta[0], cs1[0], cs1[1]);  // (the extended theta1 is not the answer's now)
        to_joint(m, nr.theta, s.q);
    }
    // the recheck by true tip errors (search._recheck)
    double th[4];
    for (int i = 0; i < 4; ++i) th[i] = s.q[i] + m.offset[i];
    tip_out = tip_of(c, th);
    bool tip_valid = true;
    const double dx = tip_out.x - x, dy = tip_out.y - y, dz = tip_out.z - z;
    // The second search (true tip errors) replaces an unreached answer only where it finds a candidate within
    // tol_mm: none exists where every tip is farther than that (each candidate's error is a tip distance).
    if (std::sqrt(dx * dx + dy * dy + dz * dz) > opt.tol_mm &&
        !(s.unreached && unreachable_by(m, x, y, z, s.r) > opt.tol_mm)) {
        c.fk_errors = true;
        const Search again = search4(c);
        if (again.found || !s.unreached) {
            for (int i = 0; i < 4; ++i) s.q[i] = again.q[i];
            tip_valid = false;
        }
    }
    for (int i = 0; i < 4; ++i) q[i] = s.q[i];
    return tip_valid;
}

void solve2(const ShortModel& m, double x, double y, double z, const double* ref, const ClosestOptions& opt,
            double* q) noexcept {
    const double exact_mm = exact::detail::fmin(kExactCandidateMm, opt.tol_mm);
    const double shift[2] = {m.offset[0] + ref[0], m.offset[1] + ref[1]};
    Nearest2 nr;
    nearest2(m, x, y, z, ref[0] + m.offset[0], nr);  // theta1 = phi, phi + pi, the reference's
    int best = -1;
    double best_cost = kInf;
    for (int k = 0; k < 3; ++k) {
        if (!(nr.dist[k] <= opt.tol_mm)) continue;
        double cost = std::sqrt(sq_dist(nr.theta[k], shift, 2));
        if (!(nr.dist[k] <= exact_mm)) cost = cost + kNotExactSelect;
        if (cost < best_cost) {
            best_cost = cost;
            best = k;
        }
    }
    if (best >= 0) {
        to_joint(m, nr.theta[best], q);
        return;
    }
    // unreachable: the nearest surface point, ties broken by the joint distance (search._nearest_reachable)
    double qk[3][2];
    best = 0;
    for (int k = 0; k < 3; ++k) {
        to_joint(m, nr.theta[k], qk[k]);
        const double d1 = wrap_angle(qk[k][0] - ref[0]), d2 = wrap_angle(qk[k][1] - ref[1]);
        const double cost = nr.dist[k] + 1e-9 * std::sqrt(d1 * d1 + d2 * d2);
        if (k == 0 || cost < best_cost) {
            best_cost = cost;
            best = k;
        }
    }
    q[0] = qk[best][0];
    q[1] = qk[best][1];
}

}  // namespace

bool make_short_model(const Chain& chain, ShortModel& out) noexcept {
    const std::size_t nn = chain.n();
    if (nn != 2 && nn != 4) return false;
    if (chain.alpha.size() != nn || chain.d.size() != nn || chain.theta_offset.size() != nn ||
        chain.lower.size() != nn || chain.upper.size() != nn)
        return false;
    const int n = static_cast<int>(nn);
    for (int i = 0; i < n; ++i) {
        if (!(std::fabs(chain.d[i]) <= kLengthEpsMm)) return false;
        if (!(chain.a[i] >= 0.0 && chain.a[i] <= kMaxLengthMm)) return false;
        if (!std::isfinite(chain.theta_offset[i])) return false;
        if (!(chain.lower[i] <= chain.upper[i])) return false;  // also refuses NaN
    }
    for (int i = 0; i + 1 < n; ++i) {  // the twists that move the tip
        const double al = chain.alpha[i];
        if (!std::isfinite(al)) return false;
        const double w = std::fabs(std::atan2(std::sin(al), std::cos(al)));
        if (!(std::fabs(w - kPi / 2) <= kTypedTwistTolRad)) return false;
    }
    const auto& a = chain.a;
    if (a[1] <= kLengthEpsMm || (n == 4 && a[3] <= kLengthEpsMm)) return false;
    if (n == 4 && std::fabs(a[1] - a[2]) <= kEqualLengthFraction * (a[1] + a[2])) return false;
    ShortModel m;
    m.n = n;
    for (int i = 0; i < n; ++i) {
        m.a[i] = a[i];
        m.offset[i] = chain.theta_offset[i];
        m.lower[i] = chain.lower[i];
        m.upper[i] = chain.upper[i];
    }
    for (int i = 0; i + 1 < n; ++i) m.eps[i] = std::sin(chain.alpha[i]) > 0 ? 1.0 : -1.0;
    if (n == 4) {
        m.L = 4.0 * (a[1] * a[1] - a[2] * a[2]);
        m.umin = a[2] - a[3];
        m.umax = a[2] + a[3];
    }
    m.full_turn = true;
    m.binding = false;
    m.wide = false;
    m.nominal = true;
    double scale = 0.0;
    for (int i = 0; i < n; ++i) {
        const double lo = m.lower[i], hi = m.upper[i], width = hi - lo;
        m.full_turn = m.full_turn && lo <= -kPi + kFullTurnSlackRad && hi >= kPi - kFullTurnSlackRad;
        m.binding = m.binding || width < kTwoPi - kFullTurnSlackRad;
        m.wide = m.wide || width > kTwoPi + kWideSlackRad;
        m.ref_lo[i] = lo - kPi;
        m.ref_hi[i] = hi + kPi;
        scale += std::fabs(a[i]);
    }
    for (int i = 0; i + 1 < n; ++i) m.nominal = m.nominal && std::fabs(std::cos(chain.alpha[i])) <= kNominalCos;
    m.scale = scale;
    m.tol_floor_mm = kTolFloorUlps * std::ldexp(1.0, -52) * exact::detail::fmax(scale, 1.0);
    double lip = 0.0;
    for (int i = 0; i < n; ++i) {
        double tail = 0.0;
        for (int k = i; k < n; ++k) tail += std::fabs(a[k]);
        lip += tail * tail;
    }
    m.lipschitz_mm = std::sqrt(lip);
    out = m;
    return true;
}

ShortAnswer solve_short_closest(const ShortModel& m, const double* target, const double* reference,
                                const ClosestOptions& opt) noexcept {
    ShortAnswer ans;
    const double x = target[0], y = target[1], z = target[2];
    static const double kZeros[4] = {0.0, 0.0, 0.0, 0.0};
    const double* ref = reference != nullptr ? reference : kZeros;
    const double far = kFarReaches * exact::detail::fmax(m.scale, 1.0);
    const double big = exact::detail::fmax(exact::detail::fmax(std::fabs(x), std::fabs(y)), std::fabs(z));
    Vec3 tip;
    bool tip_valid = false;  // solve4 returns the tip of its answer
    if (!(big <= far)) {
        // beyond FAR_REACHES reaches (the squares of eqs. 4-8 would overflow): the straight pose aimed at it
        double th[4] = {std::atan2(y, x), std::atan2(m.eps[0] * z, std::hypot(x, y)), 0.0, 0.0};
        to_joint(m, th, ans.q);
    } else if (m.n == 4) {
        tip_valid = solve4(m, x, y, z, ref, opt, ans.q, tip);
    } else {
        solve2(m, x, y, z, ref, opt, ans.q);
    }
    if (!tip_valid) {
        double th[4] = {};
        for (int i = 0; i < m.n; ++i) th[i] = ans.q[i] + m.offset[i];
        tip = fk_theta(m, th);
    }
    ans.tip[0] = tip.x;
    ans.tip[1] = tip.y;
    ans.tip[2] = tip.z;
    ans.error_mm = distance3(tip, x, y, z);
    ans.status = ans.error_mm <= opt.tol_mm ? Status::Reached : Status::Unreachable;
    return ans;
}

}  // namespace snakeik
