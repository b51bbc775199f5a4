// Follow-the-lead in the core (Python's snakeik.motion.follow, docs/follow_the_lead.md): one module step of a
// snake of N identical modules on its insertion stage.
//
// A module step (the paper's future work: "the IK solution of the nth module can be assumed by the (n+1)th
// module in the subsequent iteration"):
//
//   1. the stage advances by lead_modules module lengths L: s <- s + lead_modules L;
//   2. every follower takes the angles of the module lead_modules ahead (the lead keeps its own);
//   3. the lead's next via-point is the first point after arc length u where the path leaves the lead's
//      reachable set, seen from the lead's new base frame P (FK of the stage and the followers): for a
//      1-module lead of the paper's kind its reachable surface, gap(x) = hypot(rho - a1, z) - a2 with
//      (rho, z) the cylindrical coordinates of x in P; for a longer lead the sphere gap(x) = |x| - radius
//      about its base.  Where the gap turns from < 0 to >= 0 between two path points, 80 bisection steps;
//   4. the lead solves its exact IK to that via-point in its base frame, closest to its previous angles.
//
// While the modules leaving the stage are straight, every module boundary lands on a frame the tip has
// occupied (docs/follow_the_lead.md, "When the body reproduces the tip's path exactly").
//
// One FollowLead serves one planner (the search of a ShortSearch lead keeps scratch memory): step(),
// solve_at() and crossing() allocate nothing, take no lock and throw nothing.  Lengths mm, angles rad, the
// path and every frame in the world frame.
#pragma once

#include <vector>

#include "snakeik/chain.hpp"
#include "snakeik/exact_long.hpp"
#include "snakeik/exact_search.hpp"
#include "snakeik/exact_short.hpp"
#include "snakeik/status.hpp"

namespace snakeik {

// The lead's reachable set as seen by the via-point rule.
enum class FollowGap : int {
    Surface = 0,  // 1-module lead: hypot(rho - a1, z) - a2
    Chord = 1,    // longer lead: |x| - radius
};

// Which exact solver answers the lead's IK (closest to its previous angles).
enum class FollowSolver : int {
    ShortClosest = 0,  // 2/4-link lead, criterion "closest", full-turn ranges: solve_short_closest
    ShortSearch = 1,   // 2/4-link lead, any ranges and criteria "closest" / "limits": solve_short_search
    LongClosest = 2,   // 2n >= 6-link lead, full-turn ranges: solve_long_closest
    None = 3,          // no IK here (the caller solves it): crossing() and lead_frame() only
};

struct FollowConfig {
    Chain snake;               // the whole snake with the stage at 0 (chain.base = the robot's base pose)
    int links_per_module = 2;  // links per module
    int lead_modules = 1;      // modules in the lead
    double module_length = 0;  // L, mm (straight module = Tx(L))
    FollowGap gap = FollowGap::Surface;
    double gap_a1 = 0, gap_a2 = 0;  // Surface: the lead's link lengths a1, a2, mm
    double gap_radius = 0;          // Chord: the sphere's radius, mm
    std::vector<double> path;       // the tip's path, (k, 3) mm, k >= 2
    std::vector<double> cum;        // its arc length at every point, (k,) mm, non-decreasing, cum[0] = 0
    double tol_mm = 1e-6;           // the lead's IK: reached at or below this tip error, mm
    int long_steps = kLongClosestSteps;      // LongClosest: projected Gauss-Newton steps
    Criterion criterion = Criterion::Closest;  // ShortSearch: "closest" or "limits"
    int samples = 0;                           // ShortSearch: theta1 samples
};

// Where the path leaves the lead's reachable set.
struct FollowCrossing {
    bool found = false;  // false: the path does not leave it after u (the path's end)
    double point[3] = {};  // the via-point, mm
    double arc_mm = 0;     // its arc length along the path, mm
};

// What a module step (or a solve at one state) did.
struct FollowAnswer {
    FollowCrossing via;    // the lead's target; nothing else was done where !via.found
    double error_mm = 0;   // the lead's tip error, mm
    Status status = Status::Reached;
};

class FollowLead {
public:
    // A 2- or 4-link lead (kind ShortClosest or ShortSearch; `limits` from make_short_limits of the lead),
    // a 2n-link lead (LongClosest) or none (None: the caller solves the lead).  `model` is the lead's own, at
    // its origin.
    FollowLead(const FollowConfig& cfg, const ShortModel& model, const ShortLimits& limits, FollowSolver kind);
    FollowLead(const FollowConfig& cfg, const LongModel& model);
    explicit FollowLead(const FollowConfig& cfg);

    int n() const noexcept { return static_cast<int>(cfg_.snake.n()); }
    int lead_base() const noexcept { return lead_base_; }  // the lead's first joint index
    int lead_links() const noexcept { return n() - lead_base_; }
    double advance_mm() const noexcept { return cfg_.lead_modules * cfg_.module_length; }
    FollowSolver kind() const noexcept { return kind_; }

    // The lead's base frame (world <- lead base, row-major 4x4) at stage position s and angles q (n).
    void lead_frame(double s, const double* q, double* T) const noexcept;
    // The first point after arc length u where the path leaves the lead's reachable set from base frame T.
    FollowCrossing crossing(const double* T, double u) const noexcept;
    // At state (s, q): the via-point from u, then the lead's IK closest to `reference` (lead_links() values,
    // rad; nullptr: q's lead angles), written into q's lead angles.  Nothing is solved without a via-point
    // or with kind None (q unchanged).
    FollowAnswer solve_at(double s, double* q, double u, const double* reference) noexcept;
    // One module step from (s, q) with the last via-point at arc length u: s advanced, q shifted, the lead
    // solved closest to its previous angles.  Without a via-point (the path's end) s and q are unchanged.
    FollowAnswer step(double& s, double* q, double u) noexcept;

private:
    void init();
    void solve_lead(const double* T, const double* point, const double* reference, double* q_lead,
                    FollowAnswer& out) noexcept;

    FollowConfig cfg_;
    FollowSolver kind_;
    int lead_base_ = 0;
    ShortModel short_{};
    ShortLimits limits_{};
    LongModel long_{};
    SearchWork work_{};
    std::vector<double> shifted_;  // step()'s shifted angles (n), sized once
};

}  // namespace snakeik
