// The exact solver of the 2- and 4-link lead modules with the other criteria, samples and joint limits
// (docs/exact_solver.md, eqs. 1-10): Python's snakeik.ik.exact.search and limits for one target.
//
// solve_short_closest (exact_short.hpp) answers criterion "closest" on full-turn ranges without samples;
// this search answers the rest of what the Python batch path answered: criteria "closest", "limits" and
// "clearance" (capsule links against spheres),
// theta1 samples with their two zooms, and joint ranges narrower than a full turn (binding limits: the
// limit crossings of eq. 10 as theta1 candidates, and for targets with no solution inside the limits the
// nearest point found inside them by a grid and projected Levenberg-Marquardt steps).  One function solves
// one target; the batch is a loop over it (snakeik/batch.hpp).  Scratch memory lives in a SearchWork that
// one thread reuses from target to target (it grows with `samples`: out of memory terminates); no other
// exception, no global state.  Lengths mm, angles rad.
#pragma once

#include "snakeik/mesh.hpp"

#include <cstddef>
#include <vector>

#include "snakeik/chain.hpp"
#include "snakeik/exact_batch.hpp"
#include "snakeik/exact_short.hpp"

namespace snakeik {

// How the redundancy is resolved (snakeik.ik.redundancy.CRITERIA).
enum class Criterion : int {
    Closest = 0,    // smallest wrapped joint distance to the reference
    Limits = 1,     // nearest the middle of every joint range (normalised squares), ties by the joint distance
    Clearance = 2,  // largest smallest capsule-sphere clearance to the obstacles, ties by the joint distance
};

// DEFAULT_SAMPLES: theta1 samples of criterion "limits" when none are given, and the fewest with binding limits.
inline constexpr int kDefaultSamples = 64;

struct SearchOptions {
    Criterion criterion = Criterion::Closest;
    int samples = 0;        // evenly spaced theta1 samples from the reference's (>= 0)
    double tol_mm = 1e-6;   // reached at or below this tip error, mm (>= model.tol_floor_mm)
    bool tracking = true;   // a reference was given (criterion "closest" with samples: see solve_short_closest)
    // criterion Clearance: `spheres` spheres, centers (spheres, 3) mm and radii (spheres,) mm in the base frame
    // (caller-owned, read during the call), and the capsule radius of every link, mm
    const double* centers = nullptr;
    const double* radii = nullptr;
    std::size_t spheres = 0;
    double link_radius = 0.0;
    // and meshes (mesh.hpp), in the base frame too; their clearance is the set's (conservative) path
    const MeshSet* meshes = nullptr;
    // bounded work for a tracking loop (the teleoperation tick): criterion Closest, no samples, 4 links with
    // binding limits.  The first stage (the reference's theta1 and one Gauss-Newton step along the self-motion);
    // then at most LM_STEPS projected Levenberg-Marquardt steps from the reference (stopped when they stall),
    // the answer where they reach the target; then the theta1 candidates of existence, without the
    // DEFAULT_SAMPLES floor and the midpoints: the feasible set's end points and every limit crossing of eq. 10
    // inside joint 1's range (theta2's bisected 12 times) -- every in-limit arc of the self-motion ends at one
    // (or is a whole branch loop, which the feasible-set points meet), so where the target has a solution inside
    // the limits one of them is -- skipped for a target outside ShortLimits' box of in-limit tips or whose
    // feasible theta1 set misses joint 1's range; where none is valid, the LM steps' nearest point.  No grid,
    // no recheck.  The answer may be a farther member of the self-motion than the sampled search's, and an
    // unreached target's point a farther one.  No effect otherwise.
    bool bounded = false;
};

// One candidate of the search: DH angles (the first n used) and its error measure, mm (the violation measure of
// its branch, or its true tip error).
struct SearchCandidate {
    double th[4];
    double err;
};

// Scratch memory of solve_short_search: one per thread, reused across targets (grows to the largest need).
struct SearchWork {
    std::vector<double> t1, t1_sorted, sorted_theta, sorted_viol;
    std::vector<SearchCandidate> cand;
    std::vector<unsigned char> kin;  // per candidate: within tol_mm
    bool t1_valid = false;           // t1 holds the current target's extended theta1 candidates
};

// What the search needs beyond the model where some range is narrower than a full turn (m.binding): the
// chain (its Jacobian steers the projected Levenberg-Marquardt steps) and the grid of the nearest point inside
// the limits (limits.nearest_in_limits): `count` configurations (count, n) rad and their tips (count, 3) mm.
// Built once per model.
struct ShortLimits {
    Chain chain;  // with the identity base (targets are in the base frame)
    double cos_alpha[4] = {}, sin_alpha[4] = {};
    int count = 0;
    std::vector<double> q, tip;
    // a box (mm, base frame) holding every tip inside the limits (the grid's tips widened by the most a tip can
    // be from its nearest node): a target outside it has no solution inside the limits
    double reach_lo[3] = {}, reach_hi[3] = {};
};
// The chain must be the one `m` was made from (make_short_model); without binding limits the grid is empty.
ShortLimits make_short_limits(const Chain& chain, const ShortModel& m);

// One target: `target` (3) mm in the base frame, `reference` (n) rad in joint space (already reduced by whole
// turns).  `lim`: make_short_limits of the model's chain.  The answer's q lies inside
// the limits (clipped where no configuration found reaches the target inside them); status Reached where its
// tip is within tol_mm, else Unreachable.
ShortAnswer solve_short_search(const ShortModel& m, const ShortLimits& lim, const double* target,
                               const double* reference, const SearchOptions& opt, SearchWork& work) noexcept;

// solve_short_search for every row of `io` (threads: 0 = one per hardware thread, 1 = the calling thread only).
void solve_short_search_batch(const ShortModel& m, const ShortLimits& lim, std::size_t count, const BatchIO& io,
                              const SearchOptions& opt, std::size_t threads);

}  // namespace snakeik
