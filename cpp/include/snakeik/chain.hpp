// A serial revolute chain in standard DH form (the paper's Eq. 14), lengths mm, angles rad.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

namespace snakeik {

// T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), theta_i = q_i + theta_offset_i; the chain starts at
// `base` (a row-major 4x4 rigid transform: the robot's base pose with its insertion stage applied).
struct Chain {
    std::vector<double> a;             // (n,) mm
    std::vector<double> alpha;         // (n,) rad
    std::vector<double> d;             // (n,) mm
    std::vector<double> theta_offset;  // (n,) rad
    std::vector<double> lower;         // (n,) joint limits, rad
    std::vector<double> upper;         // (n,) rad
    std::array<double, 16> base{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};

    [[nodiscard]] std::size_t n() const noexcept { return a.size(); }
};

}  // namespace snakeik
