// Aiming lead modules of 2n >= 6 links (and any chain of the DH form): tip position + tool axis by
// Gauss-Newton from several seeds (docs/aiming.md, "Longer lead modules").
//
// 2n >= 6 joints (and the stage when it is free) for five constraints: a family of solutions of dimension
// 2n - 5 (+1).  The answer is the pose that minimum-norm Gauss-Newton steps reach from the reference (a nearby
// member of the family), or, where they do not converge, from deterministic seeds over the joint ranges (every
// other one first moved onto the target by the exact 2n-link position solver, closest to it, where that applies);
// criteria "limits" and "clearance" rank up to kAimLongCandidates converged poses.  Every answer is verified by
// the chain's own forward kinematics: a pose is Reached only within both tolerances.  One function solves one
// target; the batch is a loop over it.  No allocation, no exception, no global state.  Lengths mm, angles rad.
#pragma once

#include <cstddef>

#include "snakeik/aim.hpp"
#include "snakeik/chain.hpp"
#include "snakeik/exact_long.hpp"
#include "snakeik/status.hpp"

namespace snakeik {

inline constexpr int kAimLongMaxLinks = 16;
inline constexpr int kAimLongSeeds = 256;      // seeds tried at most (the reference first)
inline constexpr int kAimLongQuickSeeds = 32;   // seeds with opt.nearest false (maps: only what is reached)
inline constexpr int kAimLongFarSeeds = 8;     // seeds for a tip outside the workspace (stage fixed)
inline constexpr int kAimLongCandidates = 6;   // converged poses ranked by "limits" / "clearance"
inline constexpr int kAimLongSteps = 100;      // Gauss-Newton steps per seed at most

struct AimLongModel {
    Chain chain;        // the robot's chain with the identity base (targets in the frame of robot.base)
    int n = 0;          // links
    bool stage = false; // the stage position is solved too (within ins_lo..ins_hi), else fixed at s0
    double ins_lo = 0, ins_hi = 0, s0 = 0;
    double scale = 0;   // sum |a_i|, mm
    double tool = 0;    // a_n, mm: an axis error of 1 rad weighs as this many mm in the residual
    LongModel position;     // the exact 2n-link position solver of the chain (seeds on the target), if it applies
    bool has_position = false;
};
// False (and `out` untouched) for a chain of more than kAimLongMaxLinks links, without links, a zero last
// link, or lo > hi.
bool make_aim_long_model(const Chain& chain, bool stage, double ins_lo, double ins_hi, double s0,
                         AimLongModel& out) noexcept;

struct AimLongAnswer {
    double q[kAimLongMaxLinks] = {};  // joint angles, rad (the first n; inside the limits)
    double s = 0;                     // stage position, mm
    double tip[3] = {}, axis[3] = {};
    double error_mm = 0, error_rad = 0;
    double clearance_mm = 0;          // +inf without spheres
    int solutions = 0;                // distinct converged poses found (not all: the family is continuous)
    Status status = Status::Reached;
};

// `target` (3) mm and `direction` (3, unit) in the frame of robot.base; `reference` (n + 1): joints rad and the
// stage mm.  opt.samples is not used; opt.nearest false tries kAimLongQuickSeeds seeds instead of kAimLongSeeds
// (for maps that only need what is reached: a target flagged unreachable may then be reachable).
AimLongAnswer aim_long(const AimLongModel& m, const double* target, const double* direction, const double* reference,
                       const AimOptions& opt) noexcept;

// The batch: as aim_short_batch, with io.q of shape (count, n) and io.reference rows of n + 1 values.
void aim_long_batch(const AimLongModel& m, std::size_t count, const AimBatchIO& io, const AimOptions& opt,
                    std::size_t threads);

}  // namespace snakeik
