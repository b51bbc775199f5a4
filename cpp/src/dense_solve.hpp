// The small dense linear solve of the core (exact_search.cpp's projected Levenberg-Marquardt steps, aim.cpp,
// aim_long.cpp).  Internal: not installed.
#pragma once

#include <cmath>
#include <utility>

namespace snakeik {
namespace detail {

// Solves A x = b in place for an n x n row-major A (n <= 16): Gaussian elimination with partial pivoting (LAPACK
// gesv's pivoting: the first row of largest magnitude);
// the solution replaces b.  False (A, b clobbered) when a pivot is zero.
inline bool solve_dense(double* A, double* b, int n) noexcept {
    for (int c = 0; c < n; ++c) {
        int p = c;
        for (int r = c + 1; r < n; ++r)
            if (std::fabs(A[r * n + c]) > std::fabs(A[p * n + c])) p = r;
        if (!(std::fabs(A[p * n + c]) > 0)) return false;
        if (p != c) {
            for (int k = 0; k < n; ++k) std::swap(A[p * n + k], A[c * n + k]);
            std::swap(b[p], b[c]);
        }
        for (int r = c + 1; r < n; ++r) {
            const double f = A[r * n + c] / A[c * n + c];
            for (int k = c; k < n; ++k) A[r * n + k] -= f * A[c * n + k];
            b[r] -= f * b[c];
        }
    }
    for (int c = n - 1; c >= 0; --c) {
        double v = b[c];
        for (int k = c + 1; k < n; ++k) v -= A[c * n + k] * b[k];
        b[c] = v / A[c * n + c];
    }
    return true;
}

}  // namespace detail
}  // namespace snakeik
