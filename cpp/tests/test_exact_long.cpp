// The 2n-link exact solver: FK round trips of 6-, 8- and 12-link modules, the edge of reach, folded poses,
// targets on the base axis, just-outside-reach targets with their exact distance, other link lengths / twist
// signs / offsets, the model's refusals; the criteria "limits", "bending" and "clearance" (each answer exact,
// its cost no worse than the unrefined start's), tail samples, and binding joint limits (FK round trips of
// configurations inside them: every one reached, every answer inside them).  Tolerances in mm (tip) and rad.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <vector>

#include "chains.hpp"
#include "check.hpp"
#include "snakeik/exact_long.hpp"
#include "snakeik/geometry.hpp"
#include "snakeik/kinematics.hpp"

namespace {

using snakeik_test::kPi;
constexpr double kTolMm = 1e-6;  // REACHED (the default tol_mm); reachable targets come out near 1e-13 mm

// The paper's lead module of `links` links ("snake-<links/2>module"): a = (11, 53.12, ...), twists -+pi/2.
// The paper-module snake of `links` (even) links, full-turn ranges.
snakeik::Chain snake(int links) { return snakeik_test::snake(links / 2); }

double dist3(const double* a, const double* b) {
    return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

// Solves `p` (with `ref`, or none) and checks: REACHED, |fk(q) - p| <= tol, error_mm honest, q wrapped.
void check_reached(const snakeik::Chain& c, const snakeik::LongModel& m, const double* p, const double* ref,
                   int& missed) {
    std::vector<double> q(c.n());
    const snakeik::LongAnswer ans = snakeik::solve_long_closest(m, p, ref, snakeik::ClosestOptions{}, q.data());
    double tip[3];
    snakeik::fk_tip(c, q.data(), tip);
    const double err = dist3(tip, p);
    bool ok = ans.status == snakeik::Status::Reached && err <= kTolMm && std::fabs(ans.error_mm - err) <= 1e-12 &&
              dist3(ans.tip, tip) <= 1e-12 && ans.workspace_gap_mm <= kTolMm;
    for (double v : q) ok = ok && v >= -kPi && v < kPi;
    if (!ok) {
        if (missed < 5)
            std::printf("  missed: p = (%.17g, %.17g, %.17g), error %.3g mm, status %d\n", p[0], p[1], p[2], err,
                        static_cast<int>(ans.status));
        ++missed;
    }
}

void fk_round_trips(int links, int count, unsigned seed) {
    const snakeik::Chain c = snake(links);
    snakeik::LongModel m;
    CHECK(snakeik::make_long_model(c, m));
    CHECK(m.n == links && m.k == links - 4 && m.full_turn && !m.typed);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> angle(-kPi, kPi), near(-0.05, 0.05);
    std::vector<double> q(links), ref(links);
    int missed = 0;
    for (int t = 0; t < count; ++t) {
        for (int i = 0; i < links; ++i) q[i] = angle(rng);
        double p[3];
        snakeik::fk_tip(c, q.data(), p);
        check_reached(c, m, p, nullptr, missed);  // the zero reference
        for (int i = 0; i < links; ++i) ref[i] = angle(rng);
        check_reached(c, m, p, ref.data(), missed);  // a random one
        for (int i = 0; i < links; ++i) ref[i] = q[i] + near(rng);
        check_reached(c, m, p, ref.data(), missed);  // one next to a solution (tracking)
    }
    CHECK(missed == 0);
}

// Straight snakes (the reach sphere of O_1), folded poses (joints at 0 and +-pi) and the base axis.
void edge_cases(int links) {
    const snakeik::Chain c = snake(links);
    snakeik::LongModel m;
    CHECK(snakeik::make_long_model(c, m));
    std::mt19937_64 rng(7u + static_cast<unsigned>(links));
    std::uniform_real_distribution<double> angle(-kPi, kPi), unit(0.0, 1.0);
    std::vector<double> q(links);
    int missed = 0;
    for (int t = 0; t < 200; ++t) {
        for (int i = 0; i < links; ++i) q[i] = 0.0;
        q[0] = angle(rng);  // straight: |p - O_1| = sum(a[1:]), the workspace boundary
        double p[3];
        snakeik::fk_tip(c, q.data(), p);
        check_reached(c, m, p, nullptr, missed);
        for (int i = 0; i < links; ++i) {  // folded: every joint at 0 or +-(pi - 1e-9), some nudged by 1e-3
            const double u = unit(rng);
            q[i] = u < 1.0 / 3 ? 0.0 : (u < 2.0 / 3 ? kPi - 1e-9 : -kPi + 1e-9);
            if (unit(rng) < 0.5) q[i] += 1e-3 * (unit(rng) - 0.5);
        }
        snakeik::fk_tip(c, q.data(), p);
        check_reached(c, m, p, nullptr, missed);
        // on the base axis (x = y = 0): reachable for hypot(a1, z) <= sum(a[1:])
        const double zmax = std::sqrt(m.reach1 * m.reach1 - m.a1 * m.a1);
        const double axis[3] = {0.0, 0.0, (2.0 * unit(rng) - 1.0) * zmax};
        check_reached(c, m, axis, nullptr, missed);
        check_reached(c, m, axis, q.data(), missed);
    }
    CHECK(missed == 0);
    // the target at the base origin (r = 0, z = 0): reachable (foldable), theta1 free
    const double origin[3] = {0.0, 0.0, 0.0};
    check_reached(c, m, origin, nullptr, missed);
    CHECK(missed == 0);
}

// Beyond the workspace: UNREACHABLE, error_mm = the closed-form gap hypot(r - a1, z) - sum(a[1:]) and the
// tip (the straight pose aimed at the target) on the boundary.
void just_outside(int links) {
    const snakeik::Chain c = snake(links);
    snakeik::LongModel m;
    CHECK(snakeik::make_long_model(c, m));
    std::mt19937_64 rng(11u + static_cast<unsigned>(links));
    std::uniform_real_distribution<double> angle(-kPi, kPi), elev(-kPi / 2, kPi / 2);
    const double gaps[] = {2e-6, 1e-3, 0.5, 50.0, 1e4};
    std::vector<double> q(links), ref(links);
    int bad = 0;
    for (double gap : gaps)
        for (int t = 0; t < 100; ++t) {
            const double phi = angle(rng), el = elev(rng);
            // from joint 2's circle point at azimuth phi, outwards in the meridian half-plane
            const double p[3] = {(m.a1 + (m.reach1 + gap) * std::cos(el)) * std::cos(phi),
                                 (m.a1 + (m.reach1 + gap) * std::cos(el)) * std::sin(phi),
                                 (m.reach1 + gap) * std::sin(el)};
            for (int i = 0; i < links; ++i) ref[i] = angle(rng);
            const snakeik::LongAnswer ans =
                snakeik::solve_long_closest(m, p, t % 2 ? ref.data() : nullptr, snakeik::ClosestOptions{}, q.data());
            double tip[3];
            snakeik::fk_tip(c, q.data(), tip);
            const double tol = 1e-9 + 1e-12 * gap;  // the gap itself carries ~1e-13 mm of rounding
            const bool ok = ans.status == snakeik::Status::Unreachable && std::fabs(ans.error_mm - gap) <= tol &&
                            std::fabs(ans.workspace_gap_mm - gap) <= tol && dist3(tip, ans.tip) <= 1e-9 &&
                            std::fabs(dist3(tip, p) - gap) <= tol;
            if (!ok && bad++ < 5)
                std::printf("  outside: gap %.3g, error %.17g, status %d\n", gap, ans.error_mm,
                            static_cast<int>(ans.status));
        }
    CHECK(bad == 0);
    // on the base axis beyond reach: the distance is hypot(a1, z) - sum(a[1:])
    for (double extra : {1e-3, 1.0, 100.0}) {
        const double z = std::sqrt(m.reach1 * m.reach1 - m.a1 * m.a1) + extra;
        for (double sz : {1.0, -1.0}) {
            const double p[3] = {0.0, 0.0, sz * z};
            const snakeik::LongAnswer ans = snakeik::solve_long_closest(m, p, nullptr, snakeik::ClosestOptions{}, q.data());
            const double want = std::hypot(m.a1, z) - m.reach1;
            CHECK(ans.status == snakeik::Status::Unreachable);
            CHECK_NEAR(ans.error_mm, want, 1e-9);
        }
    }
    // a target just inside the tolerance band (gap below tol_mm) counts as reached
    const double p_in[3] = {m.a1 + m.reach1 + 0.5e-6, 0.0, 0.0};
    const snakeik::LongAnswer in = snakeik::solve_long_closest(m, p_in, nullptr, snakeik::ClosestOptions{}, q.data());
    CHECK(in.status == snakeik::Status::Reached);
    CHECK(in.error_mm <= kTolMm);
}

// A reference that solves the target is (nearly) returned: "closest" starts at it.
void reference_that_solves(int links) {
    const snakeik::Chain c = snake(links);
    snakeik::LongModel m;
    CHECK(snakeik::make_long_model(c, m));
    std::mt19937_64 rng(5u);
    std::uniform_real_distribution<double> angle(-2.5, 2.5);
    std::vector<double> q(links), out(links);
    double worst = 0.0;
    for (int t = 0; t < 50; ++t) {
        for (int i = 0; i < links; ++i) q[i] = angle(rng);
        double p[3];
        snakeik::fk_tip(c, q.data(), p);
        snakeik::solve_long_closest(m, p, q.data(), snakeik::ClosestOptions{}, out.data());
        for (int i = 0; i < links; ++i) worst = std::fmax(worst, std::fabs(std::remainder(out[i] - q[i], 2 * kPi)));
    }
    CHECK(worst < 1e-6);
}

// The same joint structure with other lengths, twist signs and joint offsets (6, 8 and 10 links).
void other_robots() {
    std::mt19937_64 rng(17u);
    std::uniform_real_distribution<double> len(2.0, 60.0), off(-1.0, 1.0), angle(-kPi, kPi), unit(0.0, 1.0);
    int tested = 0, tries = 0, missed = 0;
    while (tested < 8 && tries < 1000) {
        ++tries;
        const int links = 6 + 2 * static_cast<int>(unit(rng) * 3.0);
        snakeik::Chain c = snake(links);
        for (int i = 0; i < links; ++i) {
            c.a[i] = len(rng);
            c.alpha[i] = (unit(rng) < 0.5 ? -1.0 : 1.0) * kPi / 2;
            c.theta_offset[i] = off(rng);
        }
        snakeik::LongModel m;
        if (!snakeik::make_long_model(c, m)) continue;  // not foldable, or the tail's a_2 == a_3
        ++tested;
        std::vector<double> q(links);
        for (int t = 0; t < 200; ++t) {
            for (int i = 0; i < links; ++i) q[i] = angle(rng);
            double p[3];
            snakeik::fk_tip(c, q.data(), p);
            check_reached(c, m, p, nullptr, missed);
        }
    }
    CHECK(tested == 8);
    CHECK(missed == 0);
}

// What the model refuses (the Python layer says why in words).
void refusals() {
    snakeik::LongModel m;
    CHECK(!snakeik::make_long_model(snake(4), m));  // the 2-/4-link solver's
    snakeik::Chain odd = snake(8);
    for (auto* v : {&odd.a, &odd.alpha, &odd.d, &odd.theta_offset, &odd.lower, &odd.upper}) v->pop_back();
    CHECK(!snakeik::make_long_model(odd, m));
    snakeik::Chain d = snake(6);
    d.d[1] = 1.0;
    CHECK(!snakeik::make_long_model(d, m));
    snakeik::Chain twist = snake(6);
    twist.alpha[0] = -1.5;
    CHECK(!snakeik::make_long_model(twist, m));
    snakeik::Chain fold = snake(6);
    fold.a = {1, 100, 1, 2, 1, 2};  // L = (101, 3, 2): 2 max L > sum L
    CHECK(!snakeik::make_long_model(fold, m));
    snakeik::Chain tail = snake(6);
    tail.a = {11, 53.12, 11, 20, 20, 53.12};  // the tail's a_2 == a_3
    CHECK(!snakeik::make_long_model(tail, m));
    snakeik::Chain typed = snake(6);
    typed.alpha[1] = 1.5708;  // typed twists are accepted (solved nominal, then polished)
    CHECK(snakeik::make_long_model(typed, m) && m.typed);
    CHECK(snakeik::make_long_model(snake(8), m) && !m.typed && m.full_turn);
    // binding limits: solved inside them (the search's quasi-random outer joints where the starts leave them)
    snakeik::Chain lim = snake(6);
    lim.lower[2] = -1.0;
    lim.upper[2] = 1.0;
    CHECK(snakeik::make_long_model(lim, m) && !m.full_turn);
    double q[6];
    const double p[3] = {50.0, 20.0, 10.0};
    const snakeik::LongAnswer ans = snakeik::solve_long_closest(m, p, nullptr, snakeik::ClosestOptions{}, q);
    CHECK(ans.status == snakeik::Status::Reached && ans.error_mm <= 1e-6);
    CHECK(q[2] >= -1.0 - 1e-12 && q[2] <= 1.0 + 1e-12);
}

// Typed twists (1.5708 for pi/2): nominal closed form, then Newton polish on the robot itself.
void typed_twists() {
    snakeik::Chain c = snake(8);
    for (int i = 0; i < 8; ++i) c.alpha[i] = i % 2 == 0 ? -1.5708 : 1.5708;
    snakeik::LongModel m;
    CHECK(snakeik::make_long_model(c, m) && m.typed);
    std::mt19937_64 rng(3u);
    std::uniform_real_distribution<double> angle(-kPi, kPi);
    std::vector<double> q(8);
    int missed = 0, polished = 0;
    for (int t = 0; t < 200; ++t) {
        for (int i = 0; i < 8; ++i) q[i] = angle(rng);
        double p[3];
        snakeik::fk_tip(c, q.data(), p);
        std::vector<double> out(8);
        const snakeik::LongAnswer ans = snakeik::solve_long_closest(m, p, nullptr, snakeik::ClosestOptions{}, out.data());
        double tip[3];
        snakeik::fk_tip(c, out.data(), tip);
        if (!(ans.status == snakeik::Status::Reached && dist3(tip, p) <= 1e-9)) ++missed;
        polished += ans.polished ? 1 : 0;
    }
    CHECK(missed == 0);
    CHECK(polished > 0);
}

// Fed back as reference along a straight joint-space path, "closest" moves no joint more per step than
// twice the path's own per-step change (tests/test_exact_long.py's tracking test, same bound).
void tracks_a_path(unsigned seed) {
    const snakeik::Chain c = snake(8);
    snakeik::LongModel m;
    CHECK(snakeik::make_long_model(c, m));
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> angle(-1.5, 1.5);
    double q0[8], q1[8], prev[8], now[8], path[8];
    for (int j = 0; j < 8; ++j) {
        q0[j] = angle(rng);
        q1[j] = angle(rng);
        prev[j] = q0[j];
    }
    double step = 0.0, worst = 0.0;
    for (int j = 0; j < 8; ++j) step = std::fmax(step, std::fabs(q1[j] - q0[j]) / 299.0);
    bool reached = true;
    for (int t = 0; t < 300; ++t) {
        for (int j = 0; j < 8; ++j) path[j] = q0[j] + (t / 299.0) * (q1[j] - q0[j]);
        double p[3];
        snakeik::fk_tip(c, path, p);
        const snakeik::LongAnswer ans = snakeik::solve_long_closest(m, p, prev, snakeik::ClosestOptions{}, now);
        reached = reached && ans.status == snakeik::Status::Reached;
        for (int j = 0; j < 8; ++j) {
            worst = std::fmax(worst, std::fabs(std::remainder(now[j] - prev[j], 2 * kPi)));
            prev[j] = now[j];
        }
    }
    CHECK(reached);
    CHECK(worst > 0.0 && worst < 2.0 * step);
}

// The batch is the loop over the one-target call: equal to it bit for bit, with 1 or 3 threads.
void batch_equals_single_calls() {
    const snakeik::Chain c = snake(8);
    snakeik::LongModel m;
    CHECK(snakeik::make_long_model(c, m));
    const std::size_t count = 5000;  // > 2 * kMinItemsPerThread: the threads really split it
    std::mt19937_64 rng(21u);
    std::uniform_real_distribution<double> angle(-kPi, kPi), unit(0.0, 1.0);
    std::vector<double> p(3 * count), ref(8 * count), q(8);
    for (std::size_t i = 0; i < count; ++i) {
        for (int j = 0; j < 8; ++j) q[j] = angle(rng);
        snakeik::fk_tip(c, q.data(), &p[3 * i]);
        if (i % 7 == 0)
            for (int r = 0; r < 3; ++r) p[3 * i + r] *= 3.0;  // some beyond reach
        for (int j = 0; j < 8; ++j) ref[8 * i + j] = angle(rng);
    }
    bool same = true;
    for (std::size_t threads : {std::size_t{1}, std::size_t{3}}) {
        std::vector<double> bq(8 * count), tip(3 * count), err(count), gap(count);
        std::vector<std::int8_t> st(count);
        std::vector<std::uint8_t> pol(count);
        snakeik::BatchIO io;
        io.targets = p.data();
        io.reference = ref.data();
        io.ref_rows = count;
        io.q = bq.data();
        io.tip = tip.data();
        io.error_mm = err.data();
        io.status = st.data();
        snakeik::solve_long_batch(m, count, io, snakeik::LongOptions{}, threads, gap.data(), pol.data());
        for (std::size_t i = 0; i < count; i += 13) {
            double one[8];
            const snakeik::LongAnswer a =
                snakeik::solve_long_closest(m, &p[3 * i], &ref[8 * i], snakeik::ClosestOptions{}, one);
            for (int j = 0; j < 8; ++j) same = same && one[j] == bq[8 * i + j];
            same = same && a.error_mm == err[i] && static_cast<std::int8_t>(a.status) == st[i] &&
                   a.workspace_gap_mm == gap[i] && (a.polished ? 1 : 0) == pol[i] && a.tip[0] == tip[3 * i];
        }
    }
    CHECK(same);
}

}  // namespace

// Criteria and samples: each answer exact and inside the limits; "limits" and "bending" no farther from their
// centre than the answer without refinement; "clearance" no less clear than "closest" without refinement.
void criteria(int links, unsigned seed) {
    const snakeik::Chain c = snake(links);
    snakeik::LongModel m;
    CHECK(snakeik::make_long_model(c, m));
    const double centers[6] = {60.0, 20.0, 30.0, 0.0, 80.0, 0.0}, radii[2] = {15.0, 20.0};
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> angle(-1.5, 1.5);
    std::vector<double> q0(links), q(links), qs(links);
    int bad = 0, improved = 0;
    for (int t = 0; t < 100; ++t) {
        for (int i = 0; i < links; ++i) q0[i] = angle(rng);
        double p[3];
        snakeik::fk_tip(c, q0.data(), p);
        for (snakeik::LongCriterion crit : {snakeik::LongCriterion::Limits, snakeik::LongCriterion::Bending,
                                            snakeik::LongCriterion::Clearance}) {
            snakeik::LongOptions o;
            o.criterion = crit;
            o.steps = snakeik::long_default_steps(crit);
            o.centers = centers;
            o.radii = radii;
            o.spheres = 2;
            o.link_radius = 3.0;
            o.samples = t % 2 == 0 ? 0 : 16;
            const snakeik::LongAnswer a = snakeik::solve_long(m, p, nullptr, o, q.data());
            snakeik::LongOptions start = o;  // the unrefined, unperturbed start
            start.criterion = snakeik::LongCriterion::Closest;
            start.steps = 0;
            if (crit == snakeik::LongCriterion::Clearance) start.spheres = 0;
            snakeik::LongOptions same = o;
            same.steps = 0;
            const snakeik::LongOptions& base = crit == snakeik::LongCriterion::Clearance ? start : same;
            (void)snakeik::solve_long(m, p, nullptr, base, qs.data());
            double tip[3];
            snakeik::fk_tip(c, q.data(), tip);
            if (a.status != snakeik::Status::Reached || dist3(tip, p) > kTolMm) ++bad;
            double cost = 0, cost0 = 0;  // bending: sum theta^2 (offsets 0); limits on +-pi: sum (q / pi)^2
            if (crit != snakeik::LongCriterion::Clearance) {
                for (int i = 0; i < links; ++i) {
                    cost += q[i] * q[i];
                    cost0 += qs[i] * qs[i];
                }
                if (cost > cost0 + 1e-9) ++bad;
                if (cost < cost0 - 1e-6) ++improved;
            } else {
                double pts[3 * 13], pts0[3 * 13];
                snakeik::fk_points(c, q.data(), pts);
                snakeik::fk_points(c, qs.data(), pts0);
                const double cl = snakeik::capsule_sphere_min_clearance(pts, links, 2, centers, radii, 3.0);
                const double cl0 = snakeik::capsule_sphere_min_clearance(pts0, links, 2, centers, radii, 3.0);
                if (cl < cl0 - 1e-9) ++bad;
                if (cl > cl0 + 1e-6) ++improved;
            }
        }
    }
    CHECK(bad == 0);
    CHECK(improved > 100);
}

// Binding limits +-half on every joint: FK targets of configurations inside them are all reached inside them;
// a target beyond the workspace stays UNREACHABLE with q inside the limits and an honest error.
void binding_limits(int links, double half, unsigned seed) {
    const snakeik::Chain c = snakeik_test::snake(links / 2, half);
    snakeik::LongModel m;
    CHECK(snakeik::make_long_model(c, m) && !m.full_turn);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> inside(-half, half), angle(-kPi, kPi);
    std::vector<double> q0(links), q(links), ref(links);
    int missed = 0, outside = 0;
    for (int t = 0; t < 300; ++t) {
        for (int i = 0; i < links; ++i) {
            q0[i] = inside(rng);
            ref[i] = angle(rng);
        }
        double p[3], tip[3];
        snakeik::fk_tip(c, q0.data(), p);
        snakeik::LongOptions o;
        const snakeik::LongAnswer a = snakeik::solve_long(m, p, t % 2 == 0 ? ref.data() : nullptr, o, q.data());
        snakeik::fk_tip(c, q.data(), tip);
        if (a.status != snakeik::Status::Reached || dist3(tip, p) > kTolMm) {
            if (missed < 3)
                std::printf("  %d links +-%g: missed (%.6g, %.6g, %.6g) by %.3g mm\n", links, half, p[0], p[1],
                            p[2], dist3(tip, p));
            ++missed;
        }
        for (int i = 0; i < links; ++i)
            if (q[i] < -half - 1e-12 || q[i] > half + 1e-12) ++outside;
        const double len = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]), beyond = (m.scale + 50.0) / len;
        const double far[3] = {beyond * p[0], beyond * p[1], beyond * p[2]};  // 50 mm beyond the full reach
        const snakeik::LongAnswer b = snakeik::solve_long(m, far, nullptr, o, q.data());
        snakeik::fk_tip(c, q.data(), tip);
        if (b.status != snakeik::Status::Unreachable || std::fabs(dist3(tip, far) - b.error_mm) > 1e-9 ||
            b.error_mm < b.workspace_gap_mm - 1e-9) {
            if (missed < 3)
                std::printf("  %d links +-%g: far status %d err %.17g fk %.17g gap %.17g\n", links, half,
                            static_cast<int>(b.status), b.error_mm, dist3(tip, far), b.workspace_gap_mm);
            ++missed;
        }
        for (int i = 0; i < links; ++i)
            if (q[i] < -half - 1e-12 || q[i] > half + 1e-12) ++outside;
    }
    CHECK(missed == 0);
    CHECK(outside == 0);
}

int main() {
    batch_equals_single_calls();
    for (int links : {6, 8, 12}) criteria(links, 40u + static_cast<unsigned>(links));
    for (int links : {6, 8, 12})
        for (double half : {2.0, 1.0, 0.3}) binding_limits(links, half, 50u + static_cast<unsigned>(links));
    fk_round_trips(6, 700, 106u);
    fk_round_trips(8, 700, 108u);
    fk_round_trips(12, 700, 112u);
    for (int links : {6, 8, 12}) {
        edge_cases(links);
        just_outside(links);
        reference_that_solves(links);
    }
    for (unsigned seed : {11u, 12u, 13u}) tracks_a_path(seed);
    other_robots();
    refusals();
    typed_twists();
    return snakeik_test::report("test_exact_long");
}
