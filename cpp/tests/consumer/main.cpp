// Uses the installed headers and library: the straight paper 4-link module reaches 128.24 mm along x.
#include <cmath>
#include <cstdio>

#include "snakeik/kinematics.hpp"

int main() {
    const double pi = 3.14159265358979323846;
    snakeik::Chain c;
    c.a = {11.0, 53.12, 11.0, 53.12};
    c.alpha = {-pi / 2, pi / 2, -pi / 2, pi / 2};
    c.d = {0, 0, 0, 0};
    c.theta_offset = {0, 0, 0, 0};
    c.lower = {-pi, -pi, -pi, -pi};
    c.upper = {pi, pi, pi, pi};
    const double q[4] = {0, 0, 0, 0};
    double tip[3];
    snakeik::fk_tip(c, q, tip);
    const bool ok = std::fabs(tip[0] - 128.24) < 1e-12 && std::fabs(tip[1]) < 1e-12 && std::fabs(tip[2]) < 1e-12;
    std::printf("consumer: tip (%.6f, %.6f, %.6f) mm: %s\n", tip[0], tip[1], tip[2], ok ? "ok" : "WRONG");
    return ok ? 0 : 1;
}
