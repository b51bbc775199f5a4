// The exact position IK of lead modules of 2n >= 6 links (docs/long_modules.md), criterion "closest".
//
// The chain is split into its k = n - 4 outer joints and a 4-link tail.  The outer joints come from two
// starts (two minimum-norm Newton steps from the reference; the reference's own outer joints), then the
// segment towards the planar anchor (an exact closed-form solution of every workspace target); the tail is
// solved in closed form on the 4-link branch primitives (snakeik/exact_branch.hpp) in the frame the outer
// joints produce; three projected Gauss-Newton steps along the self-motion move towards the reference,
// each landing exactly on the solution set again.  A target outside the workspace hypot(r - a1, z) <=
// sum(a[1:]) gets the straight pose aimed at it, whose tip is the nearest workspace point (exact distance).
//
// One function solves one target; the batch is a loop over it.  No allocation, no exception, no global
// state: several threads may solve with one model at once.  Lengths mm, angles rad.
#pragma once

#include <cstddef>
#include <cstdint>

#include "snakeik/chain.hpp"
#include "snakeik/exact_batch.hpp"
#include "snakeik/exact_short.hpp"
#include "snakeik/status.hpp"

namespace snakeik {

// Most links of a long module the core solves (fixed-size arrays: no allocation per target).
inline constexpr int kMaxLongLinks = 64;
// Projected Gauss-Newton steps of criterion "closest" (Python's DEFAULT_STEPS["closest"]).
inline constexpr int kLongClosestSteps = 3;

// The constants of a supported 2n-link chain (n even, 6 <= n <= kMaxLongLinks): d = 0, twists within
// 1e-4 rad of +-pi/2 (the last one free), 0 <= a_i <= 1e20 mm, a_{n-2} > 0, a_n > 0, a_{n-2} != a_{n-1}
// and foldable planar segments (2 max L <= sum L).  Python's snakeik.ik.exact.long_model.LongModel, one to
// one (the tail's ExactModel as a ShortModel; the plain-float tuples of the Python model are the arrays).
struct LongModel {
    int n = 0;                           // links (even, >= 6)
    int k = 0;                           // outer joints, n - 4
    double a[kMaxLongLinks] = {};        // link lengths, mm
    double alpha[kMaxLongLinks] = {};    // nominal twists, exactly +-pi/2 (the last as given), rad
    double alpha_actual[kMaxLongLinks] = {};  // the robot's own twists, rad
    double ca[kMaxLongLinks] = {};       // cos, sin of the nominal twists
    double sa[kMaxLongLinks] = {};
    double ca_actual[kMaxLongLinks] = {};  // cos, sin of the robot's own twists
    double sa_actual[kMaxLongLinks] = {};
    bool typed = false;                  // the twists differ from +-pi/2 (answers polished on the robot)
    double offset[kMaxLongLinks] = {};   // theta offsets, rad
    double lower[kMaxLongLinks] = {};    // joint limits, rad
    double upper[kMaxLongLinks] = {};
    bool full_turn = true;               // every range holds [-pi, pi]
    ShortModel tail;                     // the 4-link tail (nominal twists, its own offsets and limits)
    double e1 = 1;                       // sin(alpha_1) = +-1
    double a1 = 0;                       // a_1, mm
    double reach1 = 0;                   // reach beyond O_1, sum(a[1:]), mm
    int segments = 0;                    // planar segments, n / 2
    double seg[kMaxLongLinks / 2] = {};  // a2 + a3, a4 + a5, ..., a_{n-2} + a_{n-1}, a_n, mm
    double sense[kMaxLongLinks / 2] = {};  // rotation sense of joint 2m about z_1, +-1
    int group[kMaxLongLinks / 2] = {};   // segment -> group (0, 1, 2) of the anchor's 3-partition
    double glen[3] = {};                 // group lengths, mm (a group may be empty: 0)
    double scale = 0;                    // sum |a|, mm
    double tol_floor_mm = 0;             // 32 ulps of max(scale, 1), mm: the smallest certifiable tol_mm
};

// Fills `out` from a chain of the supported form; false (and `out` untouched) otherwise.  The chain's
// base transform is not used: targets are in the robot's base frame (Python's solve_long ignores the base
// pose too; snakeik.solve maps it).  The Python layer says why a chain is refused.
bool make_long_model(const Chain& chain, LongModel& out) noexcept;

// One answer of the 2n-link solve (q, n values, goes to caller memory).
struct LongAnswer {
    double tip[3] = {};             // fk(q) on the robot's own twists, mm
    double error_mm = 0;            // |tip - target|, mm
    double workspace_gap_mm = 0;    // hypot(r - a1, z) - sum(a[1:]), mm: the signed distance to the workspace
    bool polished = false;          // Newton steps on the robot's own twists were taken
    Status status = Status::Reached;
};

// Criterion "closest" with the default steps (3) and samples (0), no obstacles, on full-turn joint ranges:
// the same answer as Python's snakeik.ik.exact.long.solve_long(robot, target[None], reference=reference)
// row 0.  `target` (3) mm in the robot's base frame; `reference` (n) rad as given (wrapped into [-pi, pi)
// here, as Python does) or nullptr for zeros; q_out (n) rad, wrapped.  REACHED at opt.tol_mm (raised to
// m.tol_floor_mm where below); `opt.tracking` is not used (a 2n-link reference is always tracked).  With
// binding limits (m.full_turn false: Python's seeded search, not ported) the answer is the UNREACHABLE
// zero configuration with error_mm = inf: the caller must route such robots to Python.  `steps`: the
// projected Gauss-Newton steps (0..1000).
LongAnswer solve_long_closest(const LongModel& m, const double* target, const double* reference,
                              const ClosestOptions& opt, double* q_out, int steps = kLongClosestSteps) noexcept;

// solve_long_closest for every row of `io` (io.reference may be nullptr: zeros), split over `threads`
// (0: one per hardware thread) by snakeik/batch.hpp, so row i equals a call on target i alone, bit for bit.
// gap_mm (count) and polished (count) receive LongAnswer's workspace_gap_mm and polished where not nullptr.
void solve_long_closest_batch(const LongModel& m, std::size_t count, const BatchIO& io, const ClosestOptions& opt,
                              std::size_t threads, double* gap_mm = nullptr, std::uint8_t* polished = nullptr,
                              int steps = kLongClosestSteps);

}  // namespace snakeik
