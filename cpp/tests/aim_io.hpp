// The output buffers of an aim batch and the AimBatchIO that points the batch at them (the aim tests' set-up).
#pragma once

#include <cstddef>
#include <vector>

#include "snakeik/aim.hpp"

namespace snakeik_test {

struct AimOutputs {
    std::vector<double> q, s, tip, axis, error_mm, error_rad, clearance_mm;
    std::vector<int> solutions;
    std::vector<signed char> status;
    snakeik::AimBatchIO io;

    // count targets (count, 3) and directions (count, 3) of an n-joint chain, reference (n + 1,) for every row
    AimOutputs(std::size_t count, std::size_t n, const double* targets, const double* directions,
               const double* reference)
        : q(n * count), s(count), tip(3 * count), axis(3 * count), error_mm(count), error_rad(count),
          clearance_mm(count), solutions(count), status(count) {
        io.targets = targets;
        io.directions = directions;
        io.reference = reference;
        io.q = q.data();
        io.s = s.data();
        io.tip = tip.data();
        io.axis = axis.data();
        io.error_mm = error_mm.data();
        io.error_rad = error_rad.data();
        io.clearance_mm = clearance_mm.data();
        io.solutions = solutions.data();
        io.status = status.data();
    }
};

}  // namespace snakeik_test
