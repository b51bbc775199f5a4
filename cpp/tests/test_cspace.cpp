// Configurations and certified edges among spheres (snakeik/cspace.hpp): the clearance of a hand-placed
// configuration equals the distance derived by hand; an edge that sweeps the chain through a sphere is invalid,
// one that stays away is valid and clear at 4,000 samples along it; edges leaving the joint limits are invalid;
// without obstacles only the limits count; batch rows equal single calls; an edge that grazes a sphere at the
// required clearance is invalid in bounded time (the depth limit, or the sample budget just above it).
#include <cmath>
#include <cstdint>
#include <vector>

#include "check.hpp"
#include "snakeik/cspace.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;

snakeik::ConfigSpace space() {
    snakeik::ConfigSpace cs;
    cs.chain.a = {11.0, 53.12};
    cs.chain.alpha = {-kPi / 2, kPi / 2};
    cs.chain.d = {0.0, 0.0};
    cs.chain.theta_offset = {0.0, 0.0};
    cs.chain.lower = {-2.0, -2.0};
    cs.chain.upper = {2.0, 2.0};
    cs.lo = cs.chain.lower;
    cs.hi = cs.chain.upper;
    cs.reach = {64.12, 53.12};
    // a sphere of radius 5 (+ link radius 2) centred 20 mm above the straight chain's tip region
    cs.centers = {40.0, 0.0, 20.0};
    cs.radii = {7.0};
    cs.required_mm = 0.5;
    return cs;
}

}  // namespace

int main() {
    snakeik::ConfigSpace cs = space();
    snakeik::EdgeWork w;
    // straight chain along +x: the link (11, 0, 0) -> (64.12, 0, 0) passes under the centre at 20 mm
    const double zero[2] = {0.0, 0.0};
    CHECK_NEAR(snakeik::config_clearance(cs, zero, w), 20.0 - 7.0, 1e-12);
    // q2 = -pi/2 (alpha_1 = -pi/2 turns joint 2's rotation into the x-z plane): does it hit? find by sampling:
    // the edge q2: 0 -> -1.2 or +1.2 sweeps the link up through z = 20 on one side
    const double up[2] = {0.0, 1.2}, down[2] = {0.0, -1.2};
    const bool v_up = snakeik::edge_valid(cs, zero, up, 32, w), v_down = snakeik::edge_valid(cs, zero, down, 32, w);
    CHECK(v_up != v_down);  // one side sweeps through the sphere, the other away from it
    const double* clear = v_up ? up : down;
    double least = 1e300;
    for (int k = 0; k <= 4000; ++k) {
        const double s = k / 4000.0, q[2] = {clear[0] * s, clear[1] * s};
        least = std::fmin(least, snakeik::config_clearance(cs, q, w));
    }
    CHECK(least >= cs.required_mm);
    const double* hit = v_up ? down : up;
    least = 1e300;
    for (int k = 0; k <= 4000; ++k) {
        const double s = k / 4000.0, q[2] = {hit[0] * s, hit[1] * s};
        least = std::fmin(least, snakeik::config_clearance(cs, q, w));
    }
    CHECK(least < cs.required_mm);  // the invalid one really touches
    // limits, and no obstacles
    const double out[2] = {2.5, 0.0};
    CHECK(!snakeik::edge_valid(cs, zero, out, 32, w));
    snakeik::ConfigSpace none = space();
    none.centers.clear();
    none.radii.clear();
    CHECK(snakeik::edge_valid(none, zero, down, 32, w));
    CHECK(std::isinf(snakeik::config_clearance(none, zero, w)));
    // batch == rows
    const double a[6] = {0, 0, 0, 0, 0.3, -0.2}, b[6] = {0, 1.2, 0, -1.2, -0.4, 0.9};
    std::uint8_t got[3];
    snakeik::edges_valid_batch(cs, 3, a, b, 32, got, 2);
    for (int i = 0; i < 3; ++i) CHECK((got[i] != 0) == snakeik::edge_valid(cs, a + 2 * i, b + 2 * i, 32, w));
    // an edge that keeps the clearance exactly at the requirement (joint 1 turns the chain about the axis of a
    // sphere centred on it: every distance stays the same) never certifies: invalid, and in bounded time
    snakeik::ConfigSpace graze = space();
    graze.centers = {0.0, 0.0, 40.0};
    graze.radii = {5.0};
    const double g0[2] = {0.0, 0.3}, g1[2] = {2.0, 0.3};
    graze.required_mm = snakeik::config_clearance(graze, g0, w);
    CHECK(std::fabs(snakeik::config_clearance(graze, g1, w) - graze.required_mm) < 1e-9);
    CHECK(!snakeik::edge_valid(graze, g0, g1, 32, w));
    const double c = graze.required_mm;
    graze.required_mm = c - 1e-9;  // certifiable only by intervals ~1e-9 of the edge: past the sample budget
    CHECK(!snakeik::edge_valid(graze, g0, g1, 32, w));
    graze.required_mm = c - 1e-3;  // a little room: certified
    CHECK(snakeik::edge_valid(graze, g0, g1, 32, w));
    return snakeik_test::report("test_cspace");
}
