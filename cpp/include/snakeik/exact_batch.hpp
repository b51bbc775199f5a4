// The exact solvers over a batch of targets: a loop over the one-target function (snakeik/batch.hpp), so
// row i of a batch equals a call on target i alone, bit for bit, whatever the thread count.
#pragma once

#include <cstddef>
#include <cstdint>

#include "snakeik/exact_short.hpp"

namespace snakeik {

// Contiguous row-major arrays of one batch of `count` targets for an n-joint chain.
struct BatchIO {
    const double* targets = nullptr;    // (count, 3) mm, base frame
    const double* reference = nullptr;  // (ref_rows, n) rad, joint space
    std::size_t ref_rows = 1;           // 1 (one reference for every target) or count
    double* q = nullptr;                // (count, n) out, rad
    double* tip = nullptr;              // (count, 3) out, mm
    double* error_mm = nullptr;         // (count,) out
    std::int8_t* status = nullptr;      // (count,) out: Status codes
};

// solve_short_closest for every row of `io` (threads: 0 = one per hardware thread, 1 = the calling thread only).
void solve_short_closest_batch(const ShortModel& m, std::size_t count, const BatchIO& io, const ClosestOptions& opt,
                               std::size_t threads);

}  // namespace snakeik
