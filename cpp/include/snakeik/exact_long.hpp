// The exact position IK of lead modules of 2n >= 6 links (docs/long_modules.md), every criterion.
//
// The chain is split into its k = n - 4 outer joints and a 4-link tail.  The outer joints come from two
// starts (two minimum-norm Newton steps from the criterion's centre; the centre's own outer joints), then the
// segment towards the planar anchor (an exact closed-form solution of every workspace target), and with
// joint ranges narrower than a full turn a deterministic quasi-random set of outer joints inside the limits;
// the tail is solved in closed form on the 4-link branch primitives (snakeik/exact_branch.hpp) in the frame
// the outer joints produce, inside its own limits; criterion "clearance" scores perturbations of the outer
// joints; projected Gauss-Newton steps along the self-motion then move towards the criterion's centre, each
// landing exactly on the solution set again.  A target outside the workspace hypot(r - a1, z) <= sum(a[1:])
// gets the straight pose aimed at it, whose tip is the nearest workspace point (exact distance, full-turn
// ranges), or with binding limits the nearer of that pose and the search's answer for the boundary point.
//
// One function solves one target; the batch is a loop over it.  No allocation, no exception, no global
// state: several threads may solve with one model at once.  Lengths mm, angles rad.
#pragma once

#include <cstddef>
#include <cstdint>

#include "snakeik/chain.hpp"
#include "snakeik/exact_batch.hpp"
#include "snakeik/exact_short.hpp"
#include "snakeik/mesh.hpp"
#include "snakeik/status.hpp"

namespace snakeik {

// Most links of a long module the core solves (fixed-size arrays: no allocation per target).
inline constexpr int kMaxLongLinks = 64;
// Projected Gauss-Newton steps of criterion "closest" (Python's DEFAULT_STEPS["closest"]).
inline constexpr int kLongClosestSteps = 3;
// Most extra theta1 samples of the tail (snakeik.model.bounds.MAX_THETA1_SAMPLES).
inline constexpr int kMaxLongSamples = 4096;
// Points on the segment towards the anchor (t = j / kLongSegmentPoints), outer-joint samples inside binding
// limits, perturbations scored by criterion "clearance".
inline constexpr int kLongSegmentPoints = 8;
inline constexpr int kLongLimitedSamples = 32;
inline constexpr int kLongClearanceSamples = 24;

// How the 2n-link solver resolves the redundancy (snakeik.ik.exact.long.LONG_CRITERIA).
enum class LongCriterion : int {
    Closest = 0,    // nearest the reference (wrapped joint distance)
    Limits = 1,     // nearest the middle of every joint range (normalised squares), ties by the joint distance
    Clearance = 2,  // largest smallest capsule clearance to the obstacles (sampled), ties by the joint distance
    Bending = 3,    // least total bending sum theta_i^2 (DH angles): the snake as straight as the target allows
};

// The default projected Gauss-Newton steps of a criterion (Python's DEFAULT_STEPS).
constexpr int long_default_steps(LongCriterion c) noexcept {
    return c == LongCriterion::Closest ? kLongClosestSteps : (c == LongCriterion::Clearance ? 0 : 6);
}

// The options of solve_long (validated by the caller: Python's snakeik.ik.exact.long.parse_options).
struct LongOptions {
    LongCriterion criterion = LongCriterion::Closest;
    int steps = kLongClosestSteps;  // projected Gauss-Newton steps, 0..1000 (long_default_steps)
    int samples = 0;                // extra evenly spaced theta1 candidates of the tail, 0..kMaxLongSamples
    double tol_mm = 1e-6;           // reached at or below this tip error, mm (raised to m.tol_floor_mm)
    // criterion Clearance: spheres (caller-owned, read during the call), centers (spheres, 3) and radii
    // (spheres,) mm in the base frame; meshes in the base frame (their fields' lower bounds where given; at
    // most kMeshSetMaxPoints - 1 links); the capsule radius of every link, mm
    const double* centers = nullptr;
    const double* radii = nullptr;
    std::size_t spheres = 0;
    const MeshSet* meshes = nullptr;
    double link_radius = 0.0;
    // bounded work for a tracking loop (the teleoperation tick): with binding limits, where the two starts
    // miss (and for a target outside the workspace), only kLimitsLmSteps projected Levenberg-Marquardt steps
    // from the reference (the last command) instead of the segment to the anchor, the sampled search and its
    // other starts; a reachable target far from the reference may then be answered by a nearer point
    // (UNREACHABLE), which the next call continues from.  No effect on full-turn ranges.
    bool bounded = false;
};
// Projected Levenberg-Marquardt steps of the nearest point inside binding limits (per start).
inline constexpr int kLimitsLmSteps = 40;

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

// One target: `target` (3) mm in the robot's base frame; `reference` (n) rad as given (wrapped into [-pi, pi),
// or with binding limits moved into them by whole turns, as Python does) or nullptr for zeros; q_out (n) rad,
// inside the limits (wrapped on full-turn ranges).  REACHED at opt.tol_mm (raised to m.tol_floor_mm where
// below); otherwise UNREACHABLE with the nearest point found (exact outside the workspace on full-turn ranges).
LongAnswer solve_long(const LongModel& m, const double* target, const double* reference, const LongOptions& opt,
                      double* q_out) noexcept;

// solve_long for every row of `io` (io.reference may be nullptr: zeros), split over `threads` (0: one per
// hardware thread) by snakeik/batch.hpp, so row i equals a call on target i alone, bit for bit.  gap_mm
// (count) and polished (count) receive LongAnswer's workspace_gap_mm and polished where not nullptr.
void solve_long_batch(const LongModel& m, std::size_t count, const BatchIO& io, const LongOptions& opt,
                      std::size_t threads, double* gap_mm = nullptr, std::uint8_t* polished = nullptr);

// Criterion "closest" with `steps` projected Gauss-Newton steps (0..1000), no samples, no obstacles, and
// `bounded` work (LongOptions::bounded): solve_long with those options (the IK of the teleoperation tick and
// the follow step).
inline LongAnswer solve_long_closest(const LongModel& m, const double* target, const double* reference,
                                     const ClosestOptions& opt, double* q_out, int steps = kLongClosestSteps,
                                     bool bounded = false) noexcept {
    LongOptions o;
    o.tol_mm = opt.tol_mm;
    o.steps = steps;
    o.bounded = bounded;
    return solve_long(m, target, reference, o, q_out);
}

}  // namespace snakeik
