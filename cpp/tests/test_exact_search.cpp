// The search of the 2- and 4-link exact solver (criteria "closest" and "limits", samples, joint limits) on
// round trips checked by the DH chain of snakeik/kinematics.hpp (an independent formulation): targets of
// configurations inside binding limits are reached inside them; targets reachable only outside them get a
// configuration inside the limits no farther than the best of a dense joint grid (the nearest point found);
// the limit crossings (joint 1 at a limit, theta2/3/4 at a limit: eq. 10); samples never make "closest"
// farther than without them; the batch equals its rows bit for bit at any thread count.  Lengths mm, rad.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "check.hpp"
#include "snakeik/exact_search.hpp"
#include "snakeik/kinematics.hpp"

namespace {

using snakeik::Chain;
using snakeik::Criterion;
using snakeik::SearchOptions;
using snakeik::SearchWork;
using snakeik::ShortAnswer;
using snakeik::ShortLimits;
using snakeik::ShortModel;
using snakeik::Status;

constexpr double kPi = 3.14159265358979323846;
constexpr double kTol = 1e-6;  // EXACT_TOL_MM

struct Rng {
    std::uint64_t s;
    double uniform(double lo, double hi) {
        s = s * 6364136223846793005ULL + 1442695040888963407ULL;
        return lo + (hi - lo) * static_cast<double>(s >> 11) * (1.0 / 9007199254740992.0);
    }
};

Chain limited(std::vector<double> a, std::vector<double> alpha, double half) {
    Chain c;
    const std::size_t n = a.size();
    c.a = a;
    c.alpha = alpha;
    c.d.assign(n, 0.0);
    c.theta_offset.assign(n, 0.0);
    c.lower.assign(n, -half);
    c.upper.assign(n, half);
    return c;
}

double chain_error(const Chain& c, const ShortAnswer& a, const double* p) {
    double tip[3];
    snakeik::fk_tip(c, a.q, tip);
    return std::sqrt((tip[0] - p[0]) * (tip[0] - p[0]) + (tip[1] - p[1]) * (tip[1] - p[1]) +
                     (tip[2] - p[2]) * (tip[2] - p[2]));
}

bool inside(const Chain& c, const double* q) {
    for (std::size_t i = 0; i < c.n(); ++i)
        if (!(q[i] >= c.lower[i] - 1e-12 && q[i] <= c.upper[i] + 1e-12)) return false;
    return true;
}

// The best tip distance over a grid of `g` values per joint inside the limits (an upper bound of the nearest).
double grid_best(const Chain& c, const double* p, int g) {
    const std::size_t n = c.n();
    double best = 1e300;
    std::vector<int> idx(n, 0);
    for (;;) {
        double q[4], tip[3];
        for (std::size_t i = 0; i < n; ++i) q[i] = c.lower[i] + (c.upper[i] - c.lower[i]) * idx[i] / (g - 1);
        snakeik::fk_tip(c, q, tip);
        best = std::fmin(best, std::sqrt((tip[0] - p[0]) * (tip[0] - p[0]) + (tip[1] - p[1]) * (tip[1] - p[1]) +
                                         (tip[2] - p[2]) * (tip[2] - p[2])));
        std::size_t k = 0;
        while (k < n && ++idx[k] == g) idx[k++] = 0;
        if (k == n) return best;
    }
}

void round_trips(const Chain& c, double half, Criterion crit, int count, std::uint64_t seed) {
    ShortModel m;
    CHECK(snakeik::make_short_model(c, m));
    CHECK(m.binding);
    const ShortLimits lim = snakeik::make_short_limits(c, m);
    SearchOptions opt;
    opt.criterion = crit;
    opt.samples = crit == Criterion::Limits ? snakeik::kDefaultSamples : 0;
    opt.tol_mm = kTol;
    opt.tracking = false;
    SearchWork work;
    Rng rng{seed};
    const int n = m.n;
    int reached = 0, outside_ok = 0, outside = 0;
    for (int k = 0; k < count; ++k) {
        double q[4], p[3], ref[4] = {0, 0, 0, 0};
        for (int i = 0; i < n; ++i) q[i] = rng.uniform(-half, half);
        if (k % 9 == 0) q[0] = half;  // joint 1 at its limit
        if (k % 13 == 0) q[1] = -half;  // theta2 at its limit
        snakeik::fk_tip(c, q, p);
        const ShortAnswer a = snakeik::solve_short_search(m, lim, p, ref, opt, work);
        const double e = chain_error(c, a, p);
        CHECK_NEAR(a.error_mm, e, 1e-9);
        CHECK(inside(c, a.q));
        reached += a.status == Status::Reached && e <= kTol;
        // a configuration with joints anywhere: reachable, but maybe not inside the limits
        for (int i = 0; i < n; ++i) q[i] = rng.uniform(-kPi, kPi);
        snakeik::fk_tip(c, q, p);
        const ShortAnswer b = snakeik::solve_short_search(m, lim, p, ref, opt, work);
        CHECK(inside(c, b.q));
        CHECK_NEAR(b.error_mm, chain_error(c, b, p), 1e-9);
        if (b.status != Status::Reached) {
            ++outside;
            outside_ok += b.error_mm <= grid_best(c, p, n == 4 ? 9 : 41) + 1e-9;
        }
    }
    CHECK(reached == count);
    CHECK(outside_ok == outside);
}

void batch_equals_rows(const Chain& c) {
    ShortModel m;
    CHECK(snakeik::make_short_model(c, m));
    const ShortLimits lim = snakeik::make_short_limits(c, m);
    const std::size_t count = 300, n = c.n();
    Rng rng{7};
    std::vector<double> targets(3 * count), q(n * count), tip(3 * count), err(count), ref(n, 0.1);
    std::vector<std::int8_t> status(count);
    for (std::size_t k = 0; k < count; ++k) {
        double qq[4];
        for (std::size_t i = 0; i < n; ++i) qq[i] = rng.uniform(-kPi, kPi);
        snakeik::fk_tip(c, qq, &targets[3 * k]);
    }
    snakeik::BatchIO io;
    io.targets = targets.data();
    io.reference = ref.data();
    io.ref_rows = 1;
    io.q = q.data();
    io.tip = tip.data();
    io.error_mm = err.data();
    io.status = status.data();
    SearchOptions opt;
    opt.criterion = Criterion::Limits;
    opt.samples = 16;
    for (std::size_t threads : {std::size_t{1}, std::size_t{3}}) {
        snakeik::solve_short_search_batch(m, lim, count, io, opt, threads);
        SearchWork work;
        for (std::size_t k = 0; k < count; ++k) {
            const ShortAnswer a = snakeik::solve_short_search(m, lim, &targets[3 * k], ref.data(), opt, work);
            CHECK(std::memcmp(a.q, &q[n * k], n * sizeof(double)) == 0);
            CHECK(static_cast<std::int8_t>(a.status) == status[k]);
        }
    }
}

// Samples never make "closest" farther: the answer without samples is a candidate of the one with them.
void samples_never_farther(const Chain& c) {
    ShortModel m;
    CHECK(snakeik::make_short_model(c, m));
    const ShortLimits lim = snakeik::make_short_limits(c, m);
    Rng rng{11};
    SearchWork work;
    for (int k = 0; k < 200; ++k) {
        double q[4], p[3], ref[4];
        for (int i = 0; i < m.n; ++i) q[i] = rng.uniform(-kPi, kPi), ref[i] = rng.uniform(-kPi, kPi);
        snakeik::fk_tip(c, q, p);
        SearchOptions a, b;
        a.samples = 0;
        b.samples = 24;
        const ShortAnswer x = snakeik::solve_short_search(m, lim, p, ref, a, work);
        const ShortAnswer y = snakeik::solve_short_search(m, lim, p, ref, b, work);
        CHECK(x.status == Status::Reached && y.status == Status::Reached);
        double dx = 0, dy = 0;
        for (int i = 0; i < m.n; ++i) {
            const double u = std::remainder(x.q[i] - ref[i], 2 * kPi), v = std::remainder(y.q[i] - ref[i], 2 * kPi);
            dx += u * u;
            dy += v * v;
        }
        CHECK(std::sqrt(dy) <= std::sqrt(dx) + 1e-12);
    }
}

}  // namespace

int main() {
    const std::vector<double> a4 = {11.0, 53.12, 11.0, 53.12}, al4 = {-kPi / 2, kPi / 2, -kPi / 2, kPi / 2};
    for (double half : {0.3, 1.0, 2.0}) {
        round_trips(limited(a4, al4, half), half, Criterion::Closest, 150, 1);
        round_trips(limited(a4, al4, half), half, Criterion::Limits, 100, 2);
        round_trips(limited({11.0, 53.12}, {-kPi / 2, kPi / 2}, half), half, Criterion::Limits, 200, 3);
    }
    batch_equals_rows(limited(a4, al4, 1.0));
    Chain full = limited(a4, al4, kPi);
    samples_never_farther(full);
    return snakeik_test::report("test_exact_search");
}
