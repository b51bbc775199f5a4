// Forward kinematics and the Jacobian against hand-derived cases and finite differences.
#include <cmath>
#include <vector>

#include "check.hpp"
#include "snakeik/kinematics.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;

snakeik::Chain paper_4link() {
    snakeik::Chain c;
    c.a = {11.0, 53.12, 11.0, 53.12};
    c.alpha = {-kPi / 2, kPi / 2, -kPi / 2, kPi / 2};
    c.d = {0, 0, 0, 0};
    c.theta_offset = {0, 0, 0, 0};
    c.lower = {-kPi, -kPi, -kPi, -kPi};
    c.upper = {kPi, kPi, kPi, kPi};
    return c;
}

void straight_chain_reaches_sum_of_lengths() {
    const auto c = paper_4link();
    const double q[4] = {0, 0, 0, 0};
    double tip[3];
    snakeik::fk_tip(c, q, tip);
    CHECK_NEAR(tip[0], 128.24, 1e-12);
    CHECK_NEAR(tip[1], 0.0, 1e-12);
    CHECK_NEAR(tip[2], 0.0, 1e-12);
}

void two_link_by_hand() {
    // p = (c1 (a1 + a2 c2), s1 (a1 + a2 c2), e1 a2 s2) with e1 = sin(alpha1) = -1 (docs/exact_solver.md)
    snakeik::Chain c = paper_4link();
    c.a.resize(2), c.alpha.resize(2), c.d.resize(2), c.theta_offset.resize(2), c.lower.resize(2), c.upper.resize(2);
    const double q[2] = {0.3, -0.7};
    double tip[3];
    snakeik::fk_tip(c, q, tip);
    const double r = 11.0 + 53.12 * std::cos(-0.7);
    CHECK_NEAR(tip[0], std::cos(0.3) * r, 1e-12);
    CHECK_NEAR(tip[1], std::sin(0.3) * r, 1e-12);
    CHECK_NEAR(tip[2], -53.12 * std::sin(-0.7), 1e-12);
}

void base_transform_and_points() {
    snakeik::Chain c = paper_4link();
    c.base = {0, -1, 0, 5, 1, 0, 0, -2, 0, 0, 1, 7, 0, 0, 0, 1};  // Rz(90 deg), then (5, -2, 7)
    const double q[4] = {0.1, 0.2, -0.3, 0.4};
    double pts[15], frames[80], tip[3];
    snakeik::fk_points(c, q, pts);
    snakeik::fk_frames(c, q, frames);
    snakeik::fk_tip(c, q, tip);
    CHECK_NEAR(pts[0], 5.0, 0.0);
    CHECK_NEAR(pts[1], -2.0, 0.0);
    CHECK_NEAR(pts[2], 7.0, 0.0);
    for (int r = 0; r < 3; ++r) {
        CHECK_NEAR(pts[12 + r], tip[r], 0.0);
        CHECK_NEAR(frames[64 + 4 * r + 3], tip[r], 0.0);
    }
    // the tip without the base, rotated by 90 deg about z and shifted, is the tip with it
    snakeik::Chain plain = paper_4link();
    double local[3];
    snakeik::fk_tip(plain, q, local);
    CHECK_NEAR(tip[0], -local[1] + 5.0, 1e-12);
    CHECK_NEAR(tip[1], local[0] - 2.0, 1e-12);
    CHECK_NEAR(tip[2], local[2] + 7.0, 1e-12);
    // every frame's rotation is orthonormal
    for (int k = 0; k < 5; ++k) {
        const double* T = frames + 16 * k;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
                double dot = 0;
                for (int r = 0; r < 3; ++r) dot += T[4 * r + i] * T[4 * r + j];
                CHECK_NEAR(dot, i == j ? 1.0 : 0.0, 1e-14);
            }
    }
}

void jacobian_matches_central_differences() {
    snakeik::Chain c = paper_4link();
    c.d = {0.5, -1.0, 2.0, 0.0};
    c.theta_offset = {0.1, 0.0, -0.2, 0.3};
    const double q0[4] = {0.4, -1.1, 2.0, 0.7};
    double J[12];
    snakeik::jacobian(c, q0, J);
    const double h = 1e-6;
    for (int j = 0; j < 4; ++j) {
        double qp[4], qm[4], tp[3], tm[3];
        for (int i = 0; i < 4; ++i) qp[i] = qm[i] = q0[i];
        qp[j] += h;
        qm[j] -= h;
        snakeik::fk_tip(c, qp, tp);
        snakeik::fk_tip(c, qm, tm);
        // central differences: error ~ h^2 |p'''| / 6 + eps |p| / h, about 1e-8 mm/rad here
        for (int r = 0; r < 3; ++r) CHECK_NEAR(J[4 * r + j], (tp[r] - tm[r]) / (2 * h), 1e-7);
    }
}

}  // namespace

int main() {
    straight_chain_reaches_sum_of_lengths();
    two_link_by_hand();
    base_transform_and_points();
    jacobian_matches_central_differences();
    return snakeik_test::report("test_kinematics");
}
