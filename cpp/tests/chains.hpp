// Test chains: a snake of paper modules (11 mm and 53.12 mm links, twists -pi/2, +pi/2), joint limits +-half.
#pragma once

#include "snakeik/chain.hpp"

namespace snakeik_test {

inline constexpr double kPi = 3.14159265358979323846;

inline snakeik::Chain snake(int modules, double half = kPi) {
    snakeik::Chain c;
    for (int k = 0; k < modules; ++k) {
        c.a.insert(c.a.end(), {11.0, 53.12});
        c.alpha.insert(c.alpha.end(), {-kPi / 2, kPi / 2});
    }
    const std::size_t n = c.a.size();
    c.d.assign(n, 0.0);
    c.theta_offset.assign(n, 0.0);
    c.lower.assign(n, -half);
    c.upper.assign(n, half);
    return c;
}

}  // namespace snakeik_test
