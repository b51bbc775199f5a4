// Aiming (aim.hpp): position + tool axis of the 4-link module with its insertion stage, on round trips checked
// by the DH chain of snakeik/kinematics.hpp (an independent formulation): the pose a target was made from is
// among the solutions found; every solution puts the tip on the target and the tool axis on the direction; the
// chosen answer is reached, inside the joint and insertion limits; a target beyond the reach of the stage's line
// is unreachable with an error no smaller than its distance to the reach; the batch equals its rows bit for
// bit at 1 and 3 threads.  Lengths mm, angles rad.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <vector>

#include "aim_io.hpp"
#include "check.hpp"
#include "snakeik/aim.hpp"
#include "snakeik/kinematics.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Rng {
    std::uint64_t s;
    double uniform(double lo, double hi) {
        s = s * 6364136223846793005ULL + 1442695040888963407ULL;
        return lo + (hi - lo) * static_cast<double>(s >> 11) * (1.0 / 9007199254740992.0);
    }
};

snakeik::Chain chain4(std::vector<double> a, std::vector<double> alpha, double half) {
    snakeik::Chain c;
    c.a = a;
    c.alpha = alpha;
    c.d.assign(4, 0.0);
    c.theta_offset.assign(4, 0.0);
    c.lower.assign(4, -half);
    c.upper.assign(4, half);
    return c;
}

// Tip and x axis of the tip frame for joint angles q and stage s (the stage moves the chain along x).
void pose_fk(const snakeik::Chain& c, const double* q, double s, double* tip, double* axis) {
    double f[5 * 16];
    snakeik::fk_frames(c, q, f);
    tip[0] = f[64 + 3] + s;
    tip[1] = f[64 + 7];
    tip[2] = f[64 + 11];
    axis[0] = f[64 + 0];
    axis[1] = f[64 + 4];
    axis[2] = f[64 + 8];
}

double dist3(const double* a, const double* b) {
    return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

double wrap(double a) { return a - 2 * kPi * std::floor((a + kPi) / (2 * kPi)); }

void round_trips(const snakeik::Chain& c, double half, double s_lo, double s_hi, int count) {
    snakeik::AimModel am;
    CHECK(snakeik::make_aim_model(c, s_lo, s_hi, am));
    Rng rng{7};
    snakeik::AimOptions opt;
    for (int t = 0; t < count; ++t) {
        double q[4], tip[3], axis[3];
        for (double& v : q) v = rng.uniform(-half, half);
        const double s = rng.uniform(std::max(s_lo, -60.0), std::min(s_hi, 60.0));
        pose_fk(c, q, s, tip, axis);
        snakeik::AimPose all[snakeik::kMaxAimSolutions];
        const int n = snakeik::aim_short_all(am, tip, axis, -kInf, kInf, snakeik::kDefaultAimSamples, all,
                                             snakeik::kMaxAimSolutions);
        CHECK(n >= 1 && n <= snakeik::kMaxAimSolutions);
        bool own = false;
        for (int i = 0; i < n; ++i) {
            double t2[3], a2[3];
            pose_fk(c, all[i].q, all[i].s, t2, a2);
            CHECK(dist3(t2, tip) <= 1e-6);
            CHECK(dist3(a2, axis) <= 1e-6);
            double d = std::fabs(all[i].s - s);
            for (int k = 0; k < 4; ++k) d = std::max(d, std::fabs(wrap(all[i].q[k] - q[k])));
            if (d < 1e-6) own = true;
        }
        CHECK(own);
        const double ref[5] = {0, 0, 0, 0, 0};
        const snakeik::AimAnswer a = snakeik::aim_short(am, tip, axis, ref, opt);
        CHECK(a.status == snakeik::Status::Reached);
        CHECK(a.error_mm <= 1e-6 && a.error_rad <= 1e-6);
        CHECK(a.solutions >= 1);
        CHECK(a.s >= s_lo && a.s <= s_hi);
        for (int k = 0; k < 4; ++k) CHECK(a.q[k] >= c.lower[k] && a.q[k] <= c.upper[k]);
    }
}

void unreachable(const snakeik::Chain& c) {
    snakeik::AimModel am;
    CHECK(snakeik::make_aim_model(c, -kInf, kInf, am));
    const double reach = c.a[0] + c.a[1] + c.a[2] + c.a[3];
    const double ref[5] = {0, 0, 0, 0, 0};
    const double dir[3] = {0, 0, 1};
    for (double extra : {1.0, 10.0, 100.0}) {
        const double p[3] = {5.0, 0.0, reach + extra};  // beyond the reach of every stage value
        const snakeik::AimAnswer a = snakeik::aim_short(am, p, dir, ref, snakeik::AimOptions{});
        CHECK(a.status == snakeik::Status::Unreachable);
        CHECK(a.error_mm >= extra - 1e-9);
        double tip[3], axis[3];
        pose_fk(c, a.q, a.s, tip, axis);
        CHECK(std::fabs(dist3(tip, p) - a.error_mm) <= 1e-9);
    }
}

void batch_equals_rows(const snakeik::Chain& c) {
    snakeik::AimModel am;
    CHECK(snakeik::make_aim_model(c, -40.0, 40.0, am));
    Rng rng{11};
    const std::size_t count = 5000;
    std::vector<double> targets(3 * count), dirs(3 * count);
    for (std::size_t i = 0; i < count; ++i) {
        double q[4];
        for (double& v : q) v = rng.uniform(-kPi, kPi);
        pose_fk(c, q, rng.uniform(-60, 60), &targets[3 * i], &dirs[3 * i]);
    }
    const double ref[5] = {0.1, -0.2, 0.3, 0.0, 5.0};
    for (std::size_t threads : {std::size_t{1}, std::size_t{3}}) {
        snakeik_test::AimOutputs out(count, 4, targets.data(), dirs.data(), ref);
        snakeik::aim_short_batch(am, count, out.io, snakeik::AimOptions{}, threads);
        for (std::size_t i = 0; i < count; i += 97) {
            const snakeik::AimAnswer a = snakeik::aim_short(am, &targets[3 * i], &dirs[3 * i], ref, snakeik::AimOptions{});
            CHECK(std::memcmp(a.q, &out.q[4 * i], sizeof a.q) == 0);
            CHECK(std::memcmp(&a.s, &out.s[i], sizeof a.s) == 0);
            CHECK(a.solutions == out.solutions[i]);
            CHECK(static_cast<signed char>(a.status) == out.status[i]);
            if (a.status == snakeik::Status::Reached) CHECK(a.s >= -40.0 && a.s <= 40.0);
        }
    }
}

}  // namespace

int main() {
    const double h = kPi / 2;
    const snakeik::Chain paper = chain4({11, 53.12, 11, 53.12}, {-h, h, -h, h}, kPi);
    const snakeik::Chain table = chain4({53.12, 11, 53.12, 11}, {h, -h, h, -h}, kPi);
    round_trips(paper, kPi, -kInf, kInf, 2000);
    round_trips(table, kPi, -kInf, kInf, 2000);
    round_trips(chain4({11, 53.12, 11, 53.12}, {-h, h, -h, h}, 1.0), 1.0, -30.0, 30.0, 1000);
    unreachable(paper);
    batch_equals_rows(paper);
    return snakeik_test::report("test_aim");
}
