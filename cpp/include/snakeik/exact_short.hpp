// The exact position IK of the paper's 2- and 4-link lead modules (docs/exact_solver.md, eqs. 1-10).
//
// One function solves one target; the batch is a loop over it (snakeik/batch.hpp).  No allocation, no
// exception, no global state: several threads may solve with one model at once.  Lengths mm, angles rad.
#pragma once

#include <cstddef>
#include <cstdint>

#include "snakeik/chain.hpp"
#include "snakeik/status.hpp"

namespace snakeik {

// The constants of a supported 2- or 4-link chain: d = 0, twists +-pi/2 (the closed form solves the
// nominal twists), a_2 > 0, and for 4 links a_4 > 0 and a_2 != a_3.  Python's ExactModel, one to one.
struct ShortModel {
    int n = 0;                  // 2 or 4
    double a[4] = {};           // link lengths, mm
    double eps[4] = {};         // sin(alpha_i) = +-1
    double offset[4] = {};      // theta offsets, rad
    double lower[4] = {};       // joint limits, rad
    double upper[4] = {};
    bool full_turn = true;      // every range holds [-pi, pi]
    bool binding = false;       // some range is narrower than a full turn
    bool wide = false;          // some range is wider than a full turn
    double L = 0;               // 4 (a2^2 - a3^2), eq. 4, mm^2 (0 for 2 links)
    double umin = 0, umax = 0;  // a3 -+ a4, mm
    double scale = 0;           // sum |a|, mm
    double tol_floor_mm = 0;    // TOL_FLOOR_ULPS ulps of max(scale, 1)
    double ref_lo[4] = {}, ref_hi[4] = {};
    double lipschitz_mm = 0;    // bound on |d tip / d q|, mm/rad
    bool nominal = true;        // every twist that moves the tip is +-pi/2 to float precision (|cos| <= 1e-15)
};

// Fills `out` from a chain of the supported form; false (and `out` untouched) otherwise.  The Python layer
// checks the form first and says why in its error message; this check is the core's own guard.
bool make_short_model(const Chain& chain, ShortModel& out) noexcept;

// One answer of an exact solve.
struct ShortAnswer {
    double q[4] = {};       // joint angles, rad (the first n used)
    double tip[3] = {};     // fk(q), mm
    double error_mm = 0;    // |tip - target|
    Status status = Status::Reached;
};

// Options of criterion "closest" (the redundancy resolution nearest to the reference).
// Criterion "closest" with a reference (tracking) returns the nearest member of the self-motion among those
// within this joint distance (rad, wrapped Euclidean) of the reference (docs/tracking.md: NEAREST_RADIUS).
inline constexpr double kNearestRadius = 0.125;

struct ClosestOptions {
    double tol_mm = 1e-6;   // reached at or below this tip error, mm (>= model.tol_floor_mm)
    bool tracking = true;   // a reference was given: look for the nearest member (docs/tracking.md)
};

// Criterion "closest" on full-turn joint ranges, nominal twists, no samples, no obstacles: the same answer
// as Python's snakeik.ik.exact.solve_exact for one target.  `target` (3) mm in the robot's base frame,
// `reference` (n) rad in joint space (already reduced by whole turns).  Targets beyond FAR_REACHES reaches
// get the straight pose aimed at them (UNREACHABLE).
ShortAnswer solve_short_closest(const ShortModel& m, const double* target, const double* reference,
                                const ClosestOptions& opt) noexcept;

}  // namespace snakeik
