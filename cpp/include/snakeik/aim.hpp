// Aiming the tool: exact IK for the tip position and the pointing direction of a 4-link lead module whose
// insertion stage is the fifth joint (docs/aiming.md, eqs. A1-A6).
//
// Five constraints (the tip point, and the tool axis: a unit vector, two constraints), five joints (the stage
// position s along the base x axis and theta1..theta4): finitely many solutions.  The tool axis is the x axis
// of the tip frame, from joint 4 to the tip, so the wrist (joint 4's origin) is known: w = p - a4 u (eq. A1).
// For every s the first three links place the wrist in closed form (a quadratic in cos(theta1 - phi), eq. A3;
// up to four branches), and the tool axis is reachable by joint 4 where it is perpendicular to joint 4's axis:
// g(s) = u . z3(s) = 0 (eq. A4).  The branches' end points in s are closed form (eq. A5), so every branch is a
// continuous function on a known interval; g is sampled on each (clustered at the ends) and every sign change
// is bracketed and refined (Illinois regula falsi).  One function solves one target; the batch is a loop over
// it (snakeik/batch.hpp).  No allocation, no exception, no global state.  Lengths mm, angles rad.
#pragma once

#include <cstddef>

#include "snakeik/chain.hpp"
#include "snakeik/exact_search.hpp"
#include "snakeik/exact_short.hpp"
#include "snakeik/mesh.hpp"
#include "snakeik/status.hpp"

namespace snakeik {

// The most solutions one target can have that aim_short_all reports (a 4-link module has at most 16 here:
// four branches, and the tested modules show at most 12).
inline constexpr int kMaxAimSolutions = 32;
// Samples of g per branch and segment of s (eq. A6) when none are given.
inline constexpr int kDefaultAimSamples = 4;
// The most samples per branch and segment (larger values are taken as this).
inline constexpr int kMaxAimSamples = 256;

// A 4-link module of the exact solver's form (make_short_model) with its insertion stage.
struct AimModel {
    ShortModel m;              // twists +-pi/2 (the closed form solves the nominal twists)
    Chain chain;               // the robot's own chain with the identity base (polish, checks)
    double ins_lo = 0, ins_hi = 0;  // insertion limits, mm (may be infinite)
};
// False (and `out` untouched) unless the chain has 4 links of the exact solver's form and lo <= hi.
bool make_aim_model(const Chain& chain, double ins_lo, double ins_hi, AimModel& out) noexcept;

// One configuration of the module with its stage: joint angles (rad) and stage position s (mm).
struct AimPose {
    double q[4] = {};
    double s = 0;
};

struct AimOptions {
    Criterion criterion = Criterion::Closest;  // Closest, Limits or Clearance
    int samples = kDefaultAimSamples;          // samples of g per branch and segment (>= 4)
    double tol_mm = 1e-6;                      // reached at or below this tip error, mm
    double tol_rad = 1e-6;                     // and this angle between the tool axis and the direction, rad
    bool nearest = true;  // with no solution inside the limits, descend to the nearest pose (else: the reference)
    // spheres (caller-owned, read during the call): centers (spheres, 3) mm and radii (spheres,) mm in the base
    // frame, and the capsule radius of every link, mm.  Criterion Clearance maximises the smallest clearance;
    // every criterion reports the chosen pose's clearance.
    const double* centers = nullptr;
    const double* radii = nullptr;
    std::size_t spheres = 0;
    double link_radius = 0.0;
    // and meshes (mesh.hpp; their fields' lower bounds where given), caller-owned; null: none
    const MeshSet* meshes = nullptr;
};

struct AimAnswer {
    double q[4] = {};       // joint angles, rad (inside the joint limits)
    double s = 0;           // stage position, mm (inside the insertion limits)
    double tip[3] = {};     // tip, mm (the base frame)
    double axis[3] = {};    // tool axis (unit), the base frame
    double error_mm = 0;    // |tip - target|
    double error_rad = 0;   // angle between axis and the direction asked for
    int solutions = 0;      // exact solutions inside the joint and insertion limits
    double clearance_mm = 0;  // smallest capsule-sphere clearance of the pose, mm (+inf without spheres)
    Status status = Status::Reached;
};

// Every exact solution for `target` (3) mm and `direction` (3, unit) in the robot's base frame (the frame of
// robot.base, before the stage), with the stage inside [s_lo, s_hi], whatever the joint limits (angles wrapped
// into [-pi, pi)).  Writes up to `cap` poses into `out` and returns how many it found (may exceed cap).
int aim_short_all(const AimModel& am, const double* target, const double* direction, double s_lo, double s_hi,
                  int samples, AimPose* out, int cap) noexcept;

// The solution inside the joint and insertion limits that the criterion prefers: "closest" to
// `reference` (5: q1..q4 rad, s mm; cost sum wrap(dq)^2 + (ds / scale)^2 with scale = sum |a_i|), "limits"
// nearest the middle of every joint range (ties by that distance), "clearance" the largest smallest
// capsule-sphere clearance (ties by that distance).  With none inside the limits: the pose
// inside them that a projected Gauss-Newton descent on |dp|^2 + (a4 |du|)^2 reaches from the best starts
// found, with status Unreachable unless it meets both tolerances.
AimAnswer aim_short(const AimModel& am, const double* target, const double* direction, const double* reference,
                    const AimOptions& opt) noexcept;

// The batch: targets (count, 3), directions (count, 3), reference rows (ref_rows = 1 or count, 5) -> per row
// q (count, 4), s (count,), tip (count, 3), axis (count, 3), error_mm, error_rad, clearance_mm, solutions,
// status.
struct AimBatchIO {
    const double* targets = nullptr;
    const double* directions = nullptr;
    const double* reference = nullptr;
    std::size_t ref_rows = 1;
    double* q = nullptr;
    double* s = nullptr;
    double* tip = nullptr;
    double* axis = nullptr;
    double* error_mm = nullptr;
    double* error_rad = nullptr;
    double* clearance_mm = nullptr;
    int* solutions = nullptr;
    signed char* status = nullptr;
};
void aim_short_batch(const AimModel& am, std::size_t count, const AimBatchIO& io, const AimOptions& opt,
                     std::size_t threads);

}  // namespace snakeik
