// The 2- and 4-link exact solver (criterion "closest") on its hard cases: the quadratic roots, the model's
// constants and refusals, random FK round trips (checked by the DH chain of snakeik/kinematics.hpp, an
// independent formulation), the straight snake on the reach sphere, folds (theta4 = 0, pi), the tip on joint
// 3's axis (u = 0), the base axis and the origin, targets just outside reach and their exact distances, the
// paper's Table 3 targets, far targets, tracking a reference and determinism.  Lengths mm, angles rad.
#include <cmath>
#include <cstdint>
#include <vector>

#include "check.hpp"
#include "snakeik/exact_branch.hpp"
#include "snakeik/exact_short.hpp"
#include "snakeik/kinematics.hpp"

namespace {

using snakeik::Chain;
using snakeik::ClosestOptions;
using snakeik::ShortAnswer;
using snakeik::ShortModel;
using snakeik::Status;

constexpr double kPi = 3.14159265358979323846;
constexpr double kTol = 1e-6;  // EXACT_TOL_MM

Chain chain(std::vector<double> a, std::vector<double> alpha, std::vector<double> offset = {}) {
    Chain c;
    const std::size_t n = a.size();
    c.a = a;
    c.alpha = alpha;
    c.d.assign(n, 0.0);
    c.theta_offset = offset.empty() ? std::vector<double>(n, 0.0) : offset;
    c.lower.assign(n, -kPi);
    c.upper.assign(n, kPi);
    return c;
}
Chain paper_4link() { return chain({11.0, 53.12, 11.0, 53.12}, {-kPi / 2, kPi / 2, -kPi / 2, kPi / 2}); }
Chain paper_2link() { return chain({11.0, 53.12}, {-kPi / 2, kPi / 2}); }
Chain table1_2module() { return chain({53.12, 11.0, 53.12, 11.0}, {kPi / 2, -kPi / 2, kPi / 2, -kPi / 2}); }
Chain table1_1module() { return chain({53.12, 11.0}, {kPi / 2, -kPi / 2}); }
Chain offsets_4link() {
    return chain({11.0, 53.12, 11.0, 53.12}, {-kPi / 2, kPi / 2, -kPi / 2, kPi / 2}, {0.3, -1.1, 2.0, 0.7});
}
Chain mirrored_4link() { return chain({20.0, 40.0, 15.0, 30.0}, {kPi / 2, kPi / 2, -kPi / 2, kPi / 2}); }

ShortModel model_of(const Chain& c) {
    ShortModel m;
    const bool ok = snakeik::make_short_model(c, m);
    CHECK(ok);
    return m;
}

// A small deterministic generator (splitmix64), uniform doubles in [lo, hi).
struct Rng {
    std::uint64_t s;
    double uniform(double lo, double hi) {
        std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        z ^= z >> 31;
        return lo + (hi - lo) * static_cast<double>(z >> 11) * 0x1.0p-53;
    }
};

double dist3(const double* a, const double* b) {
    return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

double joint_distance(const double* q, const double* ref, int n) {
    double s = 0.0;
    for (int i = 0; i < n; ++i) {
        const double d = snakeik::exact::wrap_angle(q[i] - ref[i]);
        s += d * d;
    }
    return std::sqrt(s);
}

// The answer's tip by the DH chain (not the solver's closed form) and its distance to the target.
double chain_error(const Chain& c, const ShortAnswer& ans, const double* target) {
    double tip[3];
    snakeik::fk_tip(c, ans.q, tip);
    return dist3(tip, target);
}

ShortAnswer solve(const ShortModel& m, const double* target, const double* ref, bool tracking = true,
                  double tol = kTol) {
    ClosestOptions opt;
    opt.tol_mm = tol;
    opt.tracking = tracking;
    return snakeik::solve_short_closest(m, target, ref, opt);
}

// ----------------------------------------------------------------------------- primitives
void quadratic_roots_are_cancellation_free() {
    using snakeik::exact::quadratic_roots;
    const auto q1 = quadratic_roots(1.0, -3.0, 2.0);
    CHECK_NEAR(q1.r1, 2.0, 1e-15);
    CHECK_NEAR(q1.r2, 1.0, 1e-15);
    // x^2 + 1e8 x + 1: the small root by the naive formula loses every digit; here it is exact to rounding
    const auto q2 = quadratic_roots(1.0, 1e8, 1.0);
    CHECK_NEAR(q2.r1 / -1e8, 1.0, 1e-15);
    CHECK_NEAR(q2.r2 / -1e-8, 1.0, 1e-15);
    // a double root: disc = 0, both roots equal
    const auto q3 = quadratic_roots(1.0, -2.0, 1.0);
    CHECK(q3.disc == 0.0);
    CHECK(q3.r1 == 1.0 && q3.r2 == 1.0);
    // complex roots: both are the real part
    const auto q4 = quadratic_roots(2.0, -4.0, 10.0);
    CHECK(q4.disc < 0.0);
    CHECK(q4.r1 == 1.0 && q4.r2 == 1.0);
    using snakeik::exact::real_roots;
    const auto l = real_roots(0.0, 2.0, -1.0);  // degree drop: linear
    CHECK(l.count == 1);
    CHECK_NEAR(l.r1, 0.5, 1e-15);
    CHECK(real_roots(0.0, 0.0, 1.0).count == 0);
    CHECK(real_roots(0.0, 0.0, 0.0).count == 0);
    const auto d = real_roots(1.0, -2.0, 1.0 + 1e-13);  // a double root pushed a hair complex is kept
    CHECK(d.count == 2);
    CHECK_NEAR(d.r1, 1.0, 1e-12);
    CHECK(real_roots(1.0, 0.0, 1.0).count == 0);  // complex roots: none
    const auto s = real_roots(1e-300, -3e-300, 2e-300);  // scaled: tiny coefficients still solved
    CHECK(s.count == 2);
    CHECK_NEAR(s.r1, 2.0, 1e-15);
    CHECK_NEAR(s.r2, 1.0, 1e-15);
}

void wrap_angle_range() {
    using snakeik::exact::wrap_angle;
    CHECK(wrap_angle(kPi) == -kPi);  // [-pi, pi)
    CHECK(wrap_angle(-kPi) == -kPi);
    CHECK_NEAR(wrap_angle(3 * kPi / 2), -kPi / 2, 1e-15);
    CHECK_NEAR(wrap_angle(1e3), 1e3 - 159 * 2 * kPi, 1e-12);
}

// ----------------------------------------------------------------------------- the model
void model_constants() {
    const ShortModel m = model_of(paper_4link());
    CHECK(m.n == 4);
    CHECK_NEAR(m.L, 4.0 * (53.12 * 53.12 - 11.0 * 11.0), 1e-9);
    CHECK_NEAR(m.umin, 11.0 - 53.12, 1e-12);
    CHECK_NEAR(m.umax, 11.0 + 53.12, 1e-12);
    CHECK_NEAR(m.scale, 128.24, 1e-12);
    CHECK_NEAR(m.tol_floor_mm, 32.0 * std::ldexp(1.0, -52) * 128.24, 1e-20);
    // sqrt(128.24^2 + 117.24^2 + 64.12^2 + 53.12^2)
    CHECK_NEAR(m.lipschitz_mm, std::sqrt(128.24 * 128.24 + 117.24 * 117.24 + 64.12 * 64.12 + 53.12 * 53.12), 1e-12);
    CHECK(m.eps[0] == -1.0 && m.eps[1] == 1.0 && m.eps[2] == -1.0);
    CHECK(m.full_turn && !m.binding && !m.wide && m.nominal);
    CHECK_NEAR(m.ref_lo[0], -2 * kPi, 1e-15);
    CHECK_NEAR(m.ref_hi[3], 2 * kPi, 1e-15);
    const ShortModel t = model_of(table1_2module());
    CHECK(t.L < 0.0);  // a2 < a3: the roots of eq. 4 can meet
    Chain typed = paper_4link();
    typed.alpha = {-1.5708, 1.5708, -1.5708, 1.5708};  // typed twists: accepted, not nominal
    CHECK(!model_of(typed).nominal);
    Chain lim = paper_4link();
    lim.lower[1] = -1.0;
    lim.upper[1] = 1.0;
    const ShortModel ml = model_of(lim);
    CHECK(!ml.full_turn && ml.binding && !ml.wide);
}

void model_refusals() {
    ShortModel m;
    m.n = 7;  // untouched on refusal
    Chain three = chain({1.0, 2.0, 3.0}, {kPi / 2, kPi / 2, kPi / 2});
    CHECK(!snakeik::make_short_model(three, m));
    Chain d = paper_4link();
    d.d[1] = 2.0;
    CHECK(!snakeik::make_short_model(d, m));
    Chain eq = paper_4link();
    eq.a[2] = 53.12;  // a2 == a3: eq. 4 degenerates
    CHECK(!snakeik::make_short_model(eq, m));
    Chain tw = paper_4link();
    tw.alpha[0] = -1.5;  // 0.07 rad from -pi/2
    CHECK(!snakeik::make_short_model(tw, m));
    Chain a2 = paper_2link();
    a2.a[1] = 0.0;
    CHECK(!snakeik::make_short_model(a2, m));
    Chain neg = paper_4link();
    neg.a[0] = -1.0;
    CHECK(!snakeik::make_short_model(neg, m));
    Chain nan = paper_4link();
    nan.alpha[1] = std::nan("");
    CHECK(!snakeik::make_short_model(nan, m));
    Chain last = paper_4link();
    last.alpha[3] = 0.3;  // the last twist does not move the tip: free
    CHECK(snakeik::make_short_model(last, m));
    m.n = 7;
    CHECK(!snakeik::make_short_model(three, m));
    CHECK(m.n == 7);
}

// ----------------------------------------------------------------------------- reachable targets
// fk(solve(fk(q))) within tol by the DH chain, with no reference, a random one and a near one.
void round_trips(const Chain& c, int count, std::uint64_t seed) {
    const ShortModel m = model_of(c);
    const int n = m.n;
    Rng rng{seed};
    int reached = 0, total = 0;
    double worst = 0.0;
    for (int k = 0; k < count; ++k) {
        double q[4], ref[4], p[3];
        for (int i = 0; i < n; ++i) q[i] = rng.uniform(-kPi, kPi);
        if (k % 7 == 0 && n == 4) q[3] = (k % 14 == 0) ? 0.0 : kPi;  // folds
        if (k % 11 == 0) q[1] = 0.0, q[2] = 0.0;                     // straight-ish
        snakeik::fk_tip(c, q, p);
        for (int mode = 0; mode < 3; ++mode) {
            for (int i = 0; i < n; ++i) {
                ref[i] = mode == 1 ? rng.uniform(-kPi, kPi) : (mode == 2 ? q[i] + rng.uniform(-0.05, 0.05) : 0.0);
            }
            const ShortAnswer ans = solve(m, p, ref, mode != 0);
            const double e = chain_error(c, ans, p);
            worst = std::fmax(worst, e);
            reached += ans.status == Status::Reached && e <= kTol;
            ++total;
            CHECK_NEAR(ans.error_mm, e, 1e-9);  // the reported error is the true tip error
        }
    }
    CHECK(reached == total);
    CHECK(worst <= kTol);
}

// The straight snake: targets on the reach sphere (horizontal, |p| = sum |a|) and a hair inside.
void straight_snake(const Chain& c) {
    const ShortModel m = model_of(c);
    const double reach = m.scale;
    for (int k = 0; k < 24; ++k) {
        const double phi = -kPi + k * (2 * kPi / 24);
        for (double f : {1.0, 1.0 - 1e-12, 1.0 - 1e-9, 1.0 - 1e-6}) {
            const double p[3] = {reach * f * std::cos(phi), reach * f * std::sin(phi), 0.0};
            const double zero[4] = {0, 0, 0, 0};
            const ShortAnswer ans = solve(m, p, zero, false);
            // 4 links reach the ball; the 2-link surface passes through the straight pose only
            const double want = m.n == 4 ? 0.0 : reach - reach * f;
            CHECK(ans.status == (want <= kTol ? Status::Reached : Status::Unreachable));
            CHECK(chain_error(c, ans, p) <= std::fmax(kTol, want * (1 + 1e-9)));
        }
    }
}

// Folds (theta4 = 0 or pi, two branches meet) and the tip on joint 3's axis (u = 0: theta3 is free).
void folds_and_free_theta3(const Chain& c) {
    const ShortModel m = model_of(c);
    Rng rng{7};
    const double cu = -m.a[2] / m.a[3];
    for (int k = 0; k < 300; ++k) {
        double q[4] = {rng.uniform(-kPi, kPi), rng.uniform(-kPi, kPi), rng.uniform(-kPi, kPi), 0.0};
        const int kind = k % 3;
        q[3] = kind == 0 ? 0.0 : (kind == 1 ? kPi : (std::fabs(cu) <= 1.0 ? std::acos(cu) : 0.0));
        q[3] -= m.offset[3];
        double p[3];
        snakeik::fk_tip(c, q, p);
        const ShortAnswer free_ans = solve(m, p, nullptr, false);
        CHECK(free_ans.status == Status::Reached);
        CHECK(chain_error(c, free_ans, p) <= kTol);
        // a reference at the answer: the solver returns it (no step away from a solution), to the conditioning
        // of a fold: there theta4 ~ sqrt(2 du / a4), so rounding of u (~1e-13 mm) moves theta4 by ~1e-7 rad
        const ShortAnswer at = solve(m, p, q, true);
        CHECK(at.status == Status::Reached);
        CHECK(chain_error(c, at, p) <= kTol);
        const bool u_zero = kind == 2 && std::fabs(cu) <= 1.0;  // else theta4 = 0 stands in: a fold
        CHECK(joint_distance(at.q, q, 4) <= (u_zero ? 1e-9 : 1e-5));
    }
}

// The base axis and the origin: reached inside, beyond at the exact distance sqrt(a1^2 + z^2) - (a2 + a3 + a4).
void base_axis(const Chain& c) {
    const ShortModel m = model_of(c);
    const double tail = m.a[1] + m.a[2] + m.a[3];
    const double zmax = std::sqrt(tail * tail - m.a[0] * m.a[0]);
    for (double f : {0.0, 0.001, 0.1, 0.5, 0.9, 0.999, 1.001, 1.01, 1.1, 1.5, 3.0}) {
        for (double sgn : {1.0, -1.0}) {
            for (double hair : {0.0, 1e-12, 1e-9}) {
                const double p[3] = {hair, 0.0, sgn * f * zmax};
                const double ref[4] = {0.4, -0.2, 0.1, 0.3};
                const ShortAnswer ans = solve(m, p, ref, true);
                const double e = chain_error(c, ans, p);
                if (f < 1.0) {
                    CHECK(ans.status == Status::Reached);
                    CHECK(e <= kTol);
                } else {
                    const double want = std::hypot(std::hypot(p[0], p[1]) - m.a[0], p[2]) - tail;
                    CHECK(ans.status == Status::Unreachable);
                    CHECK_NEAR(e, want, 1e-9);
                    CHECK_NEAR(ans.error_mm, want, 1e-9);
                }
            }
        }
    }
}

// The origin: the paper's modules reach it.
void origin() {
    for (const Chain& c : {paper_4link(), table1_2module()}) {
        const ShortModel m = model_of(c);
        const double p[3] = {0, 0, 0};
        const ShortAnswer ans = solve(m, p, nullptr, false);
        CHECK(ans.status == Status::Reached);
        CHECK(chain_error(c, ans, p) <= kTol);
    }
}

// ----------------------------------------------------------------------------- unreachable targets
// Beyond the outer shell (hypot(r - a1, z) > a2 + a3 + a4) the nearest point is at distance
// hypot(r - a1, z) - (a2 + a3 + a4): horizontal targets beyond reach at |p| - sum |a|.
void just_outside_reach(const Chain& c) {
    const ShortModel m = model_of(c);
    const double tail = m.a[1] + m.a[2] + m.a[3];
    Rng rng{11};
    for (double delta : {2e-6, 1e-5, 1e-3, 0.1, 1.0, 10.0, 1e3, 1e6}) {
        for (int k = 0; k < 16; ++k) {
            const double phi = rng.uniform(-kPi, kPi);
            const double p[3] = {(m.scale + delta) * std::cos(phi), (m.scale + delta) * std::sin(phi), 0.0};
            const double ref[4] = {rng.uniform(-kPi, kPi), rng.uniform(-kPi, kPi), rng.uniform(-kPi, kPi),
                                   rng.uniform(-kPi, kPi)};
            const ShortAnswer ans = solve(m, p, ref, k % 2 == 0);
            CHECK(ans.status == Status::Unreachable);
            CHECK_NEAR(ans.error_mm, delta, 1e-9 * std::fmax(1.0, delta));
            CHECK_NEAR(chain_error(c, ans, p), delta, 1e-9 * std::fmax(1.0, delta));
        }
    }
    // a hair outside (below tol): reached
    const double p[3] = {m.scale + 1e-9, 0.0, 0.0};
    CHECK(solve(m, p, nullptr, false).status == Status::Reached);
    // any direction beyond the shell
    for (int k = 0; k < 200; ++k) {
        const double phi = rng.uniform(-kPi, kPi), el = rng.uniform(-kPi / 2, kPi / 2);
        const double rad = tail * rng.uniform(1.0001, 3.0);
        const double rr = m.a[0] + rad * std::cos(el);  // distance from the axis
        const double p2[3] = {rr * std::cos(phi), rr * std::sin(phi), rad * std::sin(el)};
        const double want = std::hypot(std::hypot(p2[0], p2[1]) - m.a[0], p2[2]) - tail;
        const ShortAnswer ans = solve(m, p2, nullptr, false);
        CHECK(ans.status == Status::Unreachable);
        CHECK_NEAR(ans.error_mm, want, 1e-9 * std::fmax(1.0, want));
    }
}

// 2 links: every point off the surface (a torus of radii a1, a2 about the base axis; a spindle torus when
// a2 > a1) is unreachable at the exact distance to its nearer tube circle.
double torus_distance(double a1, double a2, const double* p) {
    const double r = std::hypot(p[0], p[1]);
    return std::fmin(std::fabs(std::hypot(r - a1, p[2]) - a2), std::fabs(std::hypot(r + a1, p[2]) - a2));
}

void two_link_nearest(const Chain& c) {
    const ShortModel m = model_of(c);
    Rng rng{13};
    const double R = 1.3 * m.scale;
    for (int k = 0; k < 2000; ++k) {
        const double p[3] = {rng.uniform(-R, R), rng.uniform(-R, R), rng.uniform(-R, R)};
        const double want = torus_distance(m.a[0], m.a[1], p);
        const double ref[2] = {rng.uniform(-kPi, kPi), rng.uniform(-kPi, kPi)};
        const ShortAnswer ans = solve(m, p, ref, true);
        CHECK(ans.status == (want <= kTol ? Status::Reached : Status::Unreachable));
        CHECK_NEAR(ans.error_mm, want, 1e-9);
        CHECK_NEAR(chain_error(c, ans, p), want, 1e-9);
    }
}

// Beyond FAR_REACHES reaches: the straight pose aimed at the target.
void far_targets(const Chain& c) {
    const ShortModel m = model_of(c);
    for (double s : {2e6, 1e12, 1e300}) {
        const double p[3] = {0.6 * s * m.scale, -0.0 * s, 0.8 * s * m.scale};
        const ShortAnswer ans = solve(m, p, nullptr, false);
        CHECK(ans.status == Status::Unreachable);
        for (int i = 0; i < m.n; ++i) CHECK(std::isfinite(ans.q[i]));
        // the straight pose aimed at the target: the tip seen from O1 = (a1, 0, 0) points along it
        const double v[3] = {ans.tip[0] - m.a[0], ans.tip[1], ans.tip[2]};
        const double tn = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        CHECK_NEAR(v[0] / tn, 0.6, 1e-9);
        CHECK_NEAR(v[1] / tn, 0.0, 1e-9);
        CHECK_NEAR(v[2] / tn, 0.8, 1e-9);
        CHECK_NEAR(tn, m.scale - m.a[0], 1e-9);
        CHECK(std::isfinite(ans.error_mm) && ans.error_mm > 0.9 * s * m.scale);
    }
}

// ----------------------------------------------------------------------------- the paper's Table 3
// Targets 1-5 (2 links: a surface, so a target a hair off it is unreachable at its torus distance, below the
// paper's printed error) and 6-15 (4 links: reached).
void table3() {
    struct Row {
        int links;
        double x, y, z, err_mm;
    };
    const Row rows[] = {
        {2, 35.895, 47.082, 22.319, 6.71e-4},     {2, 11.162, 32.623, -47.650, 7.98e-4},
        {2, -20.562, -35.615, 10.237, 2.33e-4},   {2, -46.787, -33.441, -25.663, 2.49e-4},
        {2, -17.643, 34.559, 45.263, 3.82e-4},    {4, -23.033, 44.716, 16.960, 0.315},
        {4, 95.978, 20.201, -7.583, 0.118},       {4, -70.092, 96.494, -13.310, 0.440},
        {4, -40.512, 21.263, -13.329, 0.093},     {4, -102.447, -12.848, -7.496, 0.027},
        {4, 4.644, 28.145, 10.142, 0.435},        {4, -42.313, -35.407, 21.584, 0.755},
        {4, 124.266, -26.778, -10.907, 1.162},    {4, 52.552, -106.386, 11.648, 0.266},
        {4, 29.670, 104.466, 19.317, 1.264},
    };
    const Chain c2 = paper_2link(), c4 = paper_4link();
    const ShortModel m2 = model_of(c2), m4 = model_of(c4);
    for (const Row& r : rows) {
        const double p[3] = {r.x, r.y, r.z};
        if (r.links == 2) {
            const ShortAnswer ans = solve(m2, p, nullptr, false);
            const double want = torus_distance(11.0, 53.12, p);
            CHECK(ans.status == Status::Unreachable);
            CHECK_NEAR(ans.error_mm, want, 1e-9);
            CHECK(ans.error_mm <= r.err_mm * 1.05);
        } else {
            const ShortAnswer ans = solve(m4, p, nullptr, false);
            CHECK(ans.status == Status::Reached);
            CHECK(chain_error(c4, ans, p) <= kTol);
        }
    }
}

// ----------------------------------------------------------------------------- the criterion
// Tracking: a target a small joint step d from the reference is solved within joint distance |d| of the
// reference (the member at the reference + d is one candidate), for all but a rare few (the nearest-member
// search is bounded work); every answer reached.
void tracking(const Chain& c) {
    const ShortModel m = model_of(c);
    Rng rng{17};
    int near = 0, reached = 0;
    const int count = 2000;
    for (int k = 0; k < count; ++k) {
        double ref[4], q[4], p[3];
        const double s = std::pow(10.0, rng.uniform(-4, -1));
        double dir[4], nrm = 0.0;
        for (int i = 0; i < 4; ++i) dir[i] = rng.uniform(-1, 1), nrm += dir[i] * dir[i];
        for (int i = 0; i < 4; ++i) {
            ref[i] = rng.uniform(-kPi, kPi);
            q[i] = ref[i] + s * dir[i] / std::sqrt(nrm);
        }
        snakeik::fk_tip(c, q, p);
        const ShortAnswer ans = solve(m, p, ref, true);
        reached += ans.status == Status::Reached && chain_error(c, ans, p) <= kTol;
        near += joint_distance(ans.q, ref, 4) <= s + 1e-9;
    }
    CHECK(reached == count);
    CHECK(near >= count - count / 500);
}

// One call is a pure function of its inputs: repeated calls agree bit for bit.
void deterministic() {
    const ShortModel m = model_of(paper_4link());
    Rng rng{19};
    for (int k = 0; k < 200; ++k) {
        const double p[3] = {rng.uniform(-140, 140), rng.uniform(-140, 140), rng.uniform(-140, 140)};
        const double ref[4] = {rng.uniform(-kPi, kPi), rng.uniform(-kPi, kPi), rng.uniform(-kPi, kPi),
                               rng.uniform(-kPi, kPi)};
        const ShortAnswer a = solve(m, p, ref, true), b = solve(m, p, ref, true);
        bool same = a.status == b.status && a.error_mm == b.error_mm;
        for (int i = 0; i < 4; ++i) same = same && a.q[i] == b.q[i];
        CHECK(same);
    }
}

// A tolerance at the float64 floor still certifies the reachable targets.
void tolerance_floor() {
    const Chain c = paper_4link();
    const ShortModel m = model_of(c);
    Rng rng{23};
    for (int k = 0; k < 200; ++k) {
        double q[4], p[3];
        for (double& v : q) v = rng.uniform(-kPi, kPi);
        snakeik::fk_tip(c, q, p);
        const ShortAnswer ans = solve(m, p, nullptr, false, 1e-9);
        CHECK(ans.status == Status::Reached);
        CHECK(ans.error_mm <= 1e-9);
    }
}

}  // namespace

int main() {
    quadratic_roots_are_cancellation_free();
    wrap_angle_range();
    model_constants();
    model_refusals();
    for (const Chain& c : {paper_4link(), table1_2module(), offsets_4link(), mirrored_4link()}) {
        round_trips(c, 1500, 1);
        straight_snake(c);
        folds_and_free_theta3(c);
        base_axis(c);
        just_outside_reach(c);
        far_targets(c);
        tracking(c);
    }
    for (const Chain& c : {paper_2link(), table1_1module(), chain({11.0, 53.12}, {-kPi / 2, kPi / 2}, {-0.4, 1.3})}) {
        round_trips(c, 1500, 3);
        straight_snake(c);
        two_link_nearest(c);
        far_targets(c);
    }
    origin();
    table3();
    deterministic();
    tolerance_floor();
    return snakeik_test::report("test_exact_short");
}
