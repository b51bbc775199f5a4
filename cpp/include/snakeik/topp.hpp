// Time-optimal path parametrisation by reachability analysis (TOPP-RA: Pham & Pham, "A New Approach to
// Time-Optimal Path Parameterization Based on Reachability Analysis", IEEE T-RO 2018), for per-joint velocity
// and acceleration limits -- the problem snakeik.motion.timing's "toppra" generator solves
// (docs/motion_in_time.md).
//
// A path q(s), s in [s_0, s_N], is given at N + 1 grid points by its derivatives q'(s_i) and q''(s_i) (d joints).
// The unknowns are x_i = sdot(s_i)^2 and, on each interval, the constant path acceleration u_i = sddot, with
// x_{i+1} = x_i + 2 (s_{i+1} - s_i) u_i.  Stage i's constraints (the "interpolation" discretisation of TOPP-RA):
//
//   velocity:      q'_j(s_i)^2 x_i <= vmax_j^2                                  (x_i <= xmax_i)
//   acceleration:  |q'_j(s_i) u_i + q''_j(s_i) x_i| <= amax_j                   (at s_i)
//                  |(q'_j(s_{i+1}) + 2 D_i q''_j(s_{i+1})) u_i + q''_j(s_{i+1}) x_i| <= amax_j   (at s_{i+1})
//
// The backward pass gives the controllable sets K_i = [min, max] of x_i from which K_{i+1} can be reached
// (K_N = {x_end}); each is a two-variable linear program in (u, x), solved exactly by eliminating u
// (Fourier-Motzkin: every pair of a lower and an upper bound on u gives a linear bound on x).  The forward pass
// takes the largest u_i that keeps x_{i+1} in K_{i+1} from x_0 = x_start.  As the Python package toppra does,
// each x_{i+1} is lowered by max(1e-8, 1e-4 x) and kept inside K_{i+1}, a margin against rounding.
//
// One call, no exception; scratch memory in a ToppWork that a caller reuses (it grows with N and d; out of
// memory terminates).
#pragma once

#include <cstddef>
#include <vector>

namespace snakeik {

// One linear constraint a u + b x <= g of a stage.
struct ToppConstraint {
    double a, b, g;
};

struct ToppWork {
    std::vector<double> klo, khi;         // the controllable sets, (N + 1)
    std::vector<ToppConstraint> c;        // one stage's constraints, (4 d + 4)
};

enum class ToppStatus : int {
    Ok = 0,
    Uncontrollable = 1,  // some controllable set is empty (the limits cannot be met, e.g. a cusp)
    BadInput = 2,        // fewer than 2 grid points, or limits not > 0
};

// `grid` (N + 1) increasing, dq and ddq (N + 1, d) row-major, vmax and amax (d) > 0; x_start, x_end >= 0 the
// squared path velocities at the ends.  Writes sd (N + 1) = sqrt(x_i) and returns Ok, or leaves sd as NaN.
ToppStatus topp_ra(std::size_t points, std::size_t d, const double* grid, const double* dq, const double* ddq,
                   const double* vmax, const double* amax, double x_start, double x_end, double* sd,
                   ToppWork& work) noexcept;

}  // namespace snakeik
