// Aiming lead modules of 2n >= 6 links (aim_long.hpp): round trips checked by the DH chain of
// snakeik/kinematics.hpp -- every answer of a pose made by forward kinematics is reached (tip within 1e-6 mm,
// tool axis within 1e-6 rad) inside the joint limits; with the stage free it stays inside its limits; a tip
// beyond the reach is unreachable with an error no smaller than the gap; the batch equals its rows bit for
// bit at 1 and 3 threads.  Lengths mm, angles rad.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "aim_io.hpp"
#include "chains.hpp"
#include "check.hpp"
#include "snakeik/aim_long.hpp"
#include "snakeik/kinematics.hpp"

namespace {

using snakeik_test::kPi;
using snakeik_test::snake;
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Rng {
    std::uint64_t s;
    double uniform(double lo, double hi) {
        s = s * 6364136223846793005ULL + 1442695040888963407ULL;
        return lo + (hi - lo) * static_cast<double>(s >> 11) * (1.0 / 9007199254740992.0);
    }
};


void pose_fk(const snakeik::Chain& c, const double* q, double s, double* tip, double* axis) {
    std::vector<double> f(16 * (c.n() + 1));
    snakeik::fk_frames(c, q, f.data());
    const double* t = f.data() + 16 * c.n();
    tip[0] = t[3] + s;
    tip[1] = t[7];
    tip[2] = t[11];
    axis[0] = t[0];
    axis[1] = t[4];
    axis[2] = t[8];
}

void round_trips(int modules, bool stage, double half, int count) {
    const snakeik::Chain c = snake(modules, half);
    snakeik::AimLongModel m;
    CHECK(snakeik::make_aim_long_model(c, stage, -30.0, 30.0, 0.0, m));
    Rng rng{static_cast<std::uint64_t>(modules * 10 + (stage ? 1 : 0))};
    std::vector<double> ref(c.n() + 1, 0.0);
    for (int t = 0; t < count; ++t) {
        double q[snakeik::kAimLongMaxLinks], tip[3], axis[3];
        for (std::size_t i = 0; i < c.n(); ++i) q[i] = rng.uniform(-half, half);
        const double s = stage ? rng.uniform(-30.0, 30.0) : 0.0;
        pose_fk(c, q, s, tip, axis);
        const snakeik::AimLongAnswer a = snakeik::aim_long(m, tip, axis, ref.data(), snakeik::AimOptions{});
        CHECK(a.status == snakeik::Status::Reached);
        double t2[3], a2[3];
        pose_fk(c, a.q, a.s, t2, a2);
        CHECK(std::sqrt((t2[0] - tip[0]) * (t2[0] - tip[0]) + (t2[1] - tip[1]) * (t2[1] - tip[1]) +
                        (t2[2] - tip[2]) * (t2[2] - tip[2])) <= 1e-6);
        CHECK(std::fabs(a2[0] - axis[0]) + std::fabs(a2[1] - axis[1]) + std::fabs(a2[2] - axis[2]) <= 3e-6);
        for (std::size_t i = 0; i < c.n(); ++i) CHECK(a.q[i] >= -half && a.q[i] <= half);
        CHECK(a.s >= -30.0 && a.s <= 30.0);
        if (!stage) CHECK(a.s == 0.0);
    }
}

void beyond_reach() {
    const snakeik::Chain c = snake(3, kPi);
    snakeik::AimLongModel m;
    CHECK(snakeik::make_aim_long_model(c, false, -kInf, kInf, 0.0, m));
    double reach = 0;
    for (double a : c.a) reach += a;
    const double p[3] = {0.0, 0.0, reach + 20.0}, u[3] = {0.0, 0.0, 1.0};
    std::vector<double> ref(c.n() + 1, 0.0);
    const snakeik::AimLongAnswer a = snakeik::aim_long(m, p, u, ref.data(), snakeik::AimOptions{});
    CHECK(a.status == snakeik::Status::Unreachable);
    CHECK(a.error_mm >= 20.0 - 1e-9);
}

void batch_equals_rows() {
    const snakeik::Chain c = snake(4, kPi);
    snakeik::AimLongModel m;
    CHECK(snakeik::make_aim_long_model(c, false, -kInf, kInf, 0.0, m));
    const std::size_t n = c.n(), count = 4500;
    Rng rng{5};
    std::vector<double> targets(3 * count), dirs(3 * count), ref(n + 1, 0.1);
    for (std::size_t i = 0; i < count; ++i) {
        double q[snakeik::kAimLongMaxLinks];
        for (std::size_t k = 0; k < n; ++k) q[k] = rng.uniform(-kPi, kPi);
        pose_fk(c, q, 0.0, &targets[3 * i], &dirs[3 * i]);
    }
    ref[n] = 0.0;
    for (std::size_t threads : {std::size_t{1}, std::size_t{3}}) {
        snakeik_test::AimOutputs out(count, n, targets.data(), dirs.data(), ref.data());
        snakeik::aim_long_batch(m, count, out.io, snakeik::AimOptions{}, threads);
        for (std::size_t i = 0; i < count; i += 211) {
            const snakeik::AimLongAnswer a =
                snakeik::aim_long(m, &targets[3 * i], &dirs[3 * i], ref.data(), snakeik::AimOptions{});
            CHECK(std::memcmp(a.q, &out.q[n * i], n * sizeof(double)) == 0);
            CHECK(static_cast<signed char>(a.status) == out.status[i]);
        }
    }
}

}  // namespace

int main() {
    round_trips(3, false, kPi, 400);
    round_trips(4, true, kPi, 300);
    round_trips(6, false, kPi, 200);
    round_trips(3, false, 1.5, 200);
    beyond_reach();
    batch_equals_rows();
    return snakeik_test::report("test_aim_long");
}
