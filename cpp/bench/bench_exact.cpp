// A driver for measuring and comparing the compiled exact solvers (not a test: see cpp/tests/).
//
//   bench_exact ROBOT SET COUNT [--repeat R] [--threads T] [--single] [--dump FILE] [--seed S] [--tol MM]
//
// ROBOT  paper-2link | paper-4link | table1-2module | snake-N (the paper's lead module of N = 6, 8, ..., 64
//        links: a = 11, 53.12, ...) | table1-N (N links: a = 53.12, 11, ...) | random4-S / randomN-S (seeded
//        random lengths, twist signs and offsets on full-turn ranges)
// SET    grid   the paper's workspace (4 links: 21^4 joint grid values round(0.3 k, 10); 2 links: 441^2; longer
//               modules: random FK targets), zero reference, no tracking
//        fk     FK targets of uniform random configurations, zero reference, no tracking
//        ref    FK targets with a uniform random reference (tracking)
//        track  FK targets with a reference within 0.05 rad of the configuration (tracking)
//        far    unreachable: random directions 1.0005-2 reaches out from the base, zero reference, no tracking
//        farref the same with a uniform random reference (tracking)
//        hard   straight snakes (theta1 random), joints at 0 / +-pi/2 / pi plus 1e-9 rad noise, zero reference
//        mixed  the seven above, COUNT / 7 each (the equality check's set)
// COUNT  targets (the first COUNT of the set; the grid is cut at COUNT)
//
// Solves the whole set with the batch function (or, with --single, one call of the one-target function per
// target) `--repeat` times (default 1) and prints the best pass: targets, seconds, targets/s, REACHED and
// UNREACHABLE counts, and the same per CPU second of the process (std::clock: what a shared machine's load does
// not add).  --dump FILE writes, per target, n joint angles, the tip error (mm) and the status as
// float64 (row-major, COUNT x (n + 2)), so that two builds can be compared on the same inputs.
//
// Instruction counts: valgrind --tool=callgrind --toggle-collect='snakeik::solve_*_batch*' bench_exact ... counts
// the batch call alone (divide by COUNT).  Lengths mm, angles rad.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "snakeik/exact_batch.hpp"
#include "snakeik/exact_long.hpp"
#include "snakeik/exact_short.hpp"
#include "snakeik/kinematics.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;

// CPU seconds of this process (all threads): on a shared machine a pass may wait for a core, which wall time
// counts and CPU time does not.
double process_cpu_seconds() {
    return static_cast<double>(std::clock()) / CLOCKS_PER_SEC;
}

[[noreturn]] void fail(const std::string& msg) {
    std::fprintf(stderr, "bench_exact: %s\n", msg.c_str());
    std::exit(2);
}

snakeik::Chain alternating(int n, double a_even, double a_odd, double alpha_even) {
    snakeik::Chain c;
    for (int i = 0; i < n; ++i) {
        c.a.push_back(i % 2 == 0 ? a_even : a_odd);
        c.alpha.push_back(i % 2 == 0 ? alpha_even : -alpha_even);
        c.d.push_back(0.0);
        c.theta_offset.push_back(0.0);
        c.lower.push_back(-kPi);
        c.upper.push_back(kPi);
    }
    return c;
}

snakeik::Chain random_chain(int n, unsigned seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> len(2.0, 60.0), off(-kPi, kPi), coin(0.0, 1.0);
    snakeik::Chain c;
    for (int i = 0; i < n; ++i) {
        c.a.push_back(len(rng));
        c.alpha.push_back(coin(rng) < 0.5 ? -kPi / 2 : kPi / 2);
        c.d.push_back(0.0);
        c.theta_offset.push_back(coin(rng) < 0.5 ? 0.0 : off(rng));
        c.lower.push_back(-kPi);
        c.upper.push_back(kPi);
    }
    return c;
}

snakeik::Chain robot(const std::string& name) {
    auto number = [&](const std::string& s) {
        char* end = nullptr;
        const long v = std::strtol(s.c_str(), &end, 10);
        if (end == s.c_str() || *end != '\0' || v <= 0 || v > 64) fail("bad number in robot name " + name);
        return static_cast<int>(v);
    };
    if (name == "paper-2link") return alternating(2, 11.0, 53.12, -kPi / 2);
    if (name == "paper-4link") return alternating(4, 11.0, 53.12, -kPi / 2);
    if (name == "table1-2module") return alternating(4, 53.12, 11.0, kPi / 2);
    if (name.rfind("snake-", 0) == 0) return alternating(number(name.substr(6)), 11.0, 53.12, -kPi / 2);
    if (name.rfind("table1-", 0) == 0) return alternating(number(name.substr(7)), 53.12, 11.0, kPi / 2);
    if (name.rfind("random", 0) == 0) {
        const std::size_t dash = name.find('-');
        if (dash == std::string::npos) fail("random robots are randomN-SEED, got " + name);
        return random_chain(number(name.substr(6, dash - 6)), static_cast<unsigned>(number(name.substr(dash + 1))));
    }
    fail("unknown robot " + name);
}

double reach(const snakeik::Chain& c) {
    double s = 0.0;
    for (double v : c.a) s += std::fabs(v);
    return s;
}

struct Set {
    std::vector<double> targets;  // (count, 3)
    std::vector<double> refs;     // (count, n)
    std::vector<std::uint8_t> tracking;  // per target: a reference was given
};

// Appends `count` targets of one kind.
void make(const snakeik::Chain& c, const std::string& kind, std::size_t count, std::mt19937_64& rng, Set& s) {
    const std::size_t n = c.n();
    std::uniform_real_distribution<double> angle(-kPi, kPi), near(-0.05, 0.05), unit(0.0, 1.0);
    std::normal_distribution<double> gauss(0.0, 1.0), tiny(0.0, 1e-9);
    std::vector<double> q(n), ref(n);
    double p[3];
    auto push = [&](const double* t, const double* r, bool tracking) {
        s.targets.insert(s.targets.end(), t, t + 3);
        s.refs.insert(s.refs.end(), r, r + n);
        s.tracking.push_back(tracking ? 1 : 0);
    };
    const std::vector<double> zero(n, 0.0);
    if (kind == "grid" && (n == 2 || n == 4)) {
        std::vector<double> g;
        if (n == 2)
            for (int k = 0; k < 441; ++k) g.push_back(-kPi + 2 * kPi * k / 441);
        else
            for (int k = -10; k <= 10; ++k) g.push_back(std::nearbyint(k * 0.3 * 1e10) / 1e10);
        const std::size_t G = g.size();
        std::size_t total = 1;
        for (std::size_t i = 0; i < n; ++i) total *= G;
        for (std::size_t idx = 0; idx < total && idx < count; ++idx) {
            std::size_t rest = idx;
            for (std::size_t i = n; i-- > 0;) {  // last joint fastest
                q[i] = g[rest % G];
                rest /= G;
            }
            snakeik::fk_tip(c, q.data(), p);
            push(p, zero.data(), false);
        }
        for (std::size_t k = total; k < count; ++k) {  // beyond the grid: random FK targets
            for (auto& v : q) v = angle(rng);
            snakeik::fk_tip(c, q.data(), p);
            push(p, zero.data(), false);
        }
        return;
    }
    for (std::size_t k = 0; k < count; ++k) {
        if (kind == "grid" || kind == "fk") {
            for (auto& v : q) v = angle(rng);
            snakeik::fk_tip(c, q.data(), p);
            push(p, zero.data(), false);
        } else if (kind == "ref") {
            for (auto& v : q) v = angle(rng);
            for (auto& v : ref) v = angle(rng);
            snakeik::fk_tip(c, q.data(), p);
            push(p, ref.data(), true);
        } else if (kind == "track") {
            for (std::size_t i = 0; i < n; ++i) {
                q[i] = angle(rng);
                ref[i] = q[i] + near(rng);
                ref[i] -= 2 * kPi * std::floor((ref[i] + kPi) / (2 * kPi));
            }
            snakeik::fk_tip(c, q.data(), p);
            push(p, ref.data(), true);
        } else if (kind == "far" || kind == "farref") {
            double d[3] = {gauss(rng), gauss(rng), gauss(rng)};
            const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            const double R = reach(c) * (unit(rng) < 0.5 ? 1.0005 + 0.01 * unit(rng) : 1.0 + unit(rng));
            for (double& v : d) v *= R / len;
            for (auto& v : ref) v = angle(rng);
            if (kind == "far")
                push(d, zero.data(), false);
            else
                push(d, ref.data(), true);
        } else if (kind == "hard") {
            const double special[4] = {0.0, kPi / 2, -kPi / 2, kPi};
            if (k % 2 == 0) {
                std::fill(q.begin(), q.end(), 0.0);
                q[0] = angle(rng);
            } else {
                for (auto& v : q) v = special[static_cast<int>(unit(rng) * 4) & 3] + tiny(rng);
            }
            snakeik::fk_tip(c, q.data(), p);
            push(p, zero.data(), false);
        } else {
            fail("unknown set " + kind);
        }
    }
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 4) {
        std::fprintf(stderr, "usage: bench_exact ROBOT SET COUNT [--repeat R] [--threads T] [--single] [--dump FILE]"
                             " [--seed S] [--tol MM]\n");
        return 2;
    }
    const std::string robot_name = argv[1], set_name = argv[2];
    const long count_arg = std::strtol(argv[3], nullptr, 10);
    if (count_arg <= 0) fail("COUNT must be a positive integer");
    const auto count = static_cast<std::size_t>(count_arg);
    int repeat = 1;
    std::size_t threads = 1;
    bool single = false;
    unsigned seed = 2024;
    double tol_mm = snakeik::ClosestOptions{}.tol_mm;
    const char* dump = nullptr;
    for (int i = 4; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--single") {
            single = true;
        } else if (i + 1 < argc && a == "--repeat") {
            repeat = std::max(1, std::atoi(argv[++i]));
        } else if (i + 1 < argc && a == "--threads") {
            threads = static_cast<std::size_t>(std::max(0, std::atoi(argv[++i])));
        } else if (i + 1 < argc && a == "--dump") {
            dump = argv[++i];
        } else if (i + 1 < argc && a == "--tol") {
            tol_mm = std::strtod(argv[++i], nullptr);
            if (!(tol_mm > 0.0)) fail("--tol must be a positive number of mm");
        } else if (i + 1 < argc && a == "--seed") {
            seed = static_cast<unsigned>(std::strtoul(argv[++i], nullptr, 10));
        } else {
            fail("unknown argument " + a);
        }
    }
    const snakeik::Chain chain = robot(robot_name);
    const std::size_t n = chain.n();
    std::mt19937_64 rng(seed);
    Set set;
    if (set_name == "mixed") {
        const char* kinds[7] = {"grid", "fk", "ref", "track", "far", "farref", "hard"};
        for (std::size_t k = 0; k < 7; ++k) make(chain, kinds[k], count / 7 + (k < count % 7), rng, set);
    } else {
        make(chain, set_name, count, rng, set);
    }

    snakeik::ShortModel sm;
    snakeik::LongModel lm;
    const bool is_short = n <= 4;
    if (is_short ? !snakeik::make_short_model(chain, sm) : !snakeik::make_long_model(chain, lm))
        fail("the robot is not a supported module");

    std::vector<double> q(count * n), tip(count * 3), err(count);
    std::vector<std::int8_t> status(count);
    auto run = [&] {
        // the tracking flag is per batch in the core: split the set into runs of equal flags
        std::size_t lo = 0;
        while (lo < count) {
            std::size_t hi = lo + 1;
            while (hi < count && set.tracking[hi] == set.tracking[lo]) ++hi;
            snakeik::ClosestOptions opt;
            opt.tol_mm = tol_mm;
            opt.tracking = set.tracking[lo] != 0;
            snakeik::BatchIO io;
            io.targets = set.targets.data() + 3 * lo;
            io.reference = set.refs.data() + n * lo;
            io.ref_rows = hi - lo;
            io.q = q.data() + n * lo;
            io.tip = tip.data() + 3 * lo;
            io.error_mm = err.data() + lo;
            io.status = status.data() + lo;
            if (single) {
                for (std::size_t i = lo; i < hi; ++i) {
                    if (is_short) {
                        const snakeik::ShortAnswer a =
                            snakeik::solve_short_closest(sm, &set.targets[3 * i], &set.refs[n * i], opt);
                        std::memcpy(&q[n * i], a.q, n * sizeof(double));
                        err[i] = a.error_mm;
                        status[i] = static_cast<std::int8_t>(a.status);
                    } else {
                        const snakeik::LongAnswer a =
                            snakeik::solve_long_closest(lm, &set.targets[3 * i], &set.refs[n * i], opt, &q[n * i]);
                        err[i] = a.error_mm;
                        status[i] = static_cast<std::int8_t>(a.status);
                    }
                }
            } else if (is_short) {
                snakeik::solve_short_closest_batch(sm, hi - lo, io, opt, threads);
            } else {
                snakeik::LongOptions lo_opt;
                lo_opt.tol_mm = opt.tol_mm;
                snakeik::solve_long_batch(lm, hi - lo, io, lo_opt, threads);
            }
            lo = hi;
        }
    };
    double best = 1e300, best_cpu = 1e300;
    for (int r = 0; r < repeat; ++r) {
        const double c0 = process_cpu_seconds();
        const auto t0 = std::chrono::steady_clock::now();
        run();
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        best = std::min(best, s);
        best_cpu = std::min(best_cpu, process_cpu_seconds() - c0);
    }
    std::size_t reached = 0, unreachable = 0;
    for (std::int8_t v : status) {
        reached += v == static_cast<std::int8_t>(snakeik::Status::Reached);
        unreachable += v == static_cast<std::int8_t>(snakeik::Status::Unreachable);
    }
    std::printf("%s %s: %zu targets, best of %d: %.4f s, %.0f targets/s (%s, %zu thread(s); CPU time %.4f s, "
                "%.0f targets per CPU second); reached %zu, unreachable %zu\n",
                robot_name.c_str(), set_name.c_str(), count, repeat, best, static_cast<double>(count) / best,
                single ? "one-target calls" : "batch", threads, best_cpu, static_cast<double>(count) / best_cpu,
                reached, unreachable);
    if (dump != nullptr) {
        std::FILE* f = std::fopen(dump, "wb");
        if (f == nullptr) fail(std::string("cannot write ") + dump);
        std::vector<double> row(n + 2);
        for (std::size_t i = 0; i < count; ++i) {
            for (std::size_t k = 0; k < n; ++k) row[k] = q[n * i + k];
            row[n] = err[i];
            row[n + 1] = status[i];
            if (std::fwrite(row.data(), sizeof(double), n + 2, f) != n + 2) fail(std::string("cannot write ") + dump);
        }
        std::fclose(f);
    }
    return 0;
}
