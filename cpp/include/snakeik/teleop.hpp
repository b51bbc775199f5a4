// Streaming IK for teleoperation, one tick per call (Python's snakeik.motion.Teleop, docs/motion_in_time.md).
//
// Each step: the exact IK of the target closest to a reference (the previous tick's IK solution, "goal", or
// the last command), then every joint moved toward that configuration as fast as its velocity and
// acceleration limits allow -- a discrete-time exact clamp: the joint's next velocity is the largest one from
// which it can still stop at the goal, and before its joint limit, under the acceleration limit,
//
//     v_stop(e) = a dt (sqrt(1/4 + 2 |e| / (a dt^2)) - 1/2),
//
// capped by the velocity limit, the remaining distance |e| / dt and v +- a dt -- so the commands' finite
// differences never exceed the limits; with spheres, a command is kept only if its clearance exceeds the
// required clearance plus the distance the chain can travel while braking from it, else the joints brake.
// An unreachable target gives the nearest reachable configuration (status Unreachable, error_mm).
//
// One Teleop serves one control loop: step() allocates nothing (joint limits narrower than a full turn:
// the search's scratch memory is grown by a solve in the constructor), takes no lock and throws nothing.
// Lengths mm, angles rad, targets in the world frame.
#pragma once

#include <cstdint>
#include <vector>

#include "snakeik/exact_long.hpp"
#include "snakeik/exact_search.hpp"
#include "snakeik/exact_short.hpp"
#include "snakeik/mesh_field.hpp"

namespace snakeik {

inline constexpr int kTeleopMaxJoints = kMaxLongLinks;

// What a step did (Python's TeleopStatus).
enum class TeleopStatus : int {
    Tracking = 0,     // the command is at the target's IK solution
    Moving = 1,       // moving toward it, limited by velocity/acceleration
    Unreachable = 2,  // the target is out of reach: heading for the nearest reachable configuration
    Blocked = 3,      // the obstacle guard is braking
};

// Which exact solver answers the IK (criterion "closest" to the reference).
enum class TeleopSolver : int {
    ShortClosest = 0,  // 2/4 links, full-turn ranges: solve_short_closest
    ShortSearch = 1,   // 2/4 links, any ranges: solve_short_search
    LongClosest = 2,   // 2n >= 6 links, full-turn ranges: solve_long_closest
};

struct TeleopConfig {
    int n = 0;                  // joints
    double rate_hz = 1000.0;    // ticks per second
    double vmax[kTeleopMaxJoints] = {};   // velocity limits, rad/s (> 0)
    double amax[kTeleopMaxJoints] = {};   // acceleration limits, rad/s^2 (> 0)
    double lower[kTeleopMaxJoints] = {};  // joint limits, rad
    double upper[kTeleopMaxJoints] = {};
    bool reference_goal = true;  // IK reference: the previous IK solution (true) or the last command
    double tol_mm = 1e-6;        // reached at or below this tip error, mm
    int long_steps = kLongClosestSteps;
    // the robot's base pose (world <- base, row-major 4x4): targets are moved into the base frame
    bool base_identity = true;
    double base_pose[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    // the obstacle guard (no spheres: none).  radii include the links' capsule radius; reach[i] bounds how far
    // a point of the chain moves per rad of joint i (the lengths beyond it), mm
    std::vector<double> centers;  // (m, 3), mm, world frame
    std::vector<double> radii;    // (m,)
    // and mesh obstacles by their conservative distance fields (mesh_field.hpp; caller-owned, alive as long as
    // the Teleop), world frame, with the links' capsule radius
    std::vector<const MeshField*> fields;
    double link_radius = 0.0;
    double required_mm = 0.0;
    double reach[kTeleopMaxJoints] = {};
    // the chain for the guard, world frame: DH columns, base rotation (row-major 3x3) and base point
    double a[kTeleopMaxJoints] = {}, d[kTeleopMaxJoints] = {};
    double ca[kTeleopMaxJoints] = {}, sa[kTeleopMaxJoints] = {}, off[kTeleopMaxJoints] = {};
    double base_rot[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double base_pt[3] = {0, 0, 0};
};

class Teleop {
public:
    // A 2- or 4-link module (kind ShortClosest or ShortSearch; `limits` from make_short_limits), or a 2n-link one.
    Teleop(const TeleopConfig& cfg, const ShortModel& model, const ShortLimits& limits, TeleopSolver kind,
           const double* q0);
    Teleop(const TeleopConfig& cfg, const LongModel& model, const double* q0);

    // At rest at q0 (n values, inside the limits; nullptr: all zeros).
    void reset(const double* q0) noexcept;
    // One tick toward `target` (3, mm, world frame, finite): the new command is q().
    TeleopStatus step(const double* target) noexcept;

    const double* q() const noexcept { return q_; }        // the last command, rad
    const double* v() const noexcept { return v_; }        // its velocity, rad/s
    const double* goal() const noexcept { return goal_; }  // the last IK solution, rad
    TeleopStatus status() const noexcept { return status_; }
    bool reachable() const noexcept { return reachable_; }
    double error_mm() const noexcept { return error_mm_; }  // the goal's tip error, 0 when reachable
    std::int64_t ticks() const noexcept { return ticks_; }
    int n() const noexcept { return cfg_.n; }
    bool guarded() const noexcept { return !cfg_.radii.empty() || !cfg_.fields.empty(); }
    // The smallest capsule clearance of configuration q to the spheres (exact) and the meshes (their fields'
    // lower bounds), mm (+inf without obstacles).
    double clearance_mm(const double* q) const noexcept;

private:
    void solve(const double* target_world, double* goal, double& err) noexcept;
    double stop_motion(const double* v) const noexcept;

    TeleopConfig cfg_;
    TeleopSolver kind_;
    ShortModel short_{};
    ShortLimits limits_{};
    LongModel long_{};
    SearchWork work_{};
    double dt_ = 0.001;
    double adt_[kTeleopMaxJoints] = {};
    double q_[kTeleopMaxJoints] = {}, v_[kTeleopMaxJoints] = {}, goal_[kTeleopMaxJoints] = {};
    TeleopStatus status_ = TeleopStatus::Tracking;
    bool reachable_ = true;
    double error_mm_ = 0.0;
    std::int64_t ticks_ = 0;
};

}  // namespace snakeik
