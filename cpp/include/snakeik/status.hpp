// Status codes of one IK answer; the values are those of Python's snakeik.Status.
#pragma once

#include <cstdint>

namespace snakeik {

enum class Status : std::int8_t {
    Reached = 0,        // tip within the tolerance
    Unreachable = 1,    // outside the workspace: q is the nearest reachable configuration found
    MaxIterations = 2,  // (iterative methods only)
    Stalled = 3,        // (iterative methods only)
    Approximate = 4,    // (the paper's method only)
    Collision = 5,      // reachable, but no collision-free configuration found
    OutsideLimits = 6,  // tip within tolerance with q outside the joint limits
};

}  // namespace snakeik
