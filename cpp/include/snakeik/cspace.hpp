// Validity of configurations and certified joint-space edges among obstacles, for the planners and the
// shortcutting (Python's snakeik.motion.cspace.ConfigChecker, docs/motion_in_time.md).
//
// A configuration's clearance is the smallest capsule clearance of its links: to spheres (radii already
// including the links' capsule radius) |closest point of the link axis - centre| - radius, and to meshes the
// conservative lower bound of their distance fields (mesh_field.hpp), never above the exact value.  A
// configuration is valid inside the joint limits with clearance >= required_mm.
//
// An edge a -> b (a joint-space straight line) is certified, not sampled: between two configurations of it
// whose points move at most h mm apart, with clearances c0 and c1, the clearance stays >= (c0 + c1 - h) / 2
// (it is 1-Lipschitz in the link end points, and no point of the chain moves more than sum_j |dq_j| R_j, R_j
// the reach beyond joint j).  The edge starts with min(initial, ceil(motion / max(required, sweep_tol)))
// intervals; an interval not certified is split in four, down to 29 levels; a sample below required_mm, or an
// interval still not certified at the last level (the edge touches), makes the edge invalid, and so does an
// edge whose certification would take more than 200,000 clearance evaluations (one grazing an obstacle at the
// required clearance along a stretch: the safe verdict).  Below that budget the verdict is the same whatever
// the order the intervals are visited in (Python visited them level by level).
//
// No allocation per call (the scratch memory is the caller's EdgeWork), no exception, no global state.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "snakeik/chain.hpp"
#include "snakeik/mesh_field.hpp"

namespace snakeik {

struct ConfigSpace {
    Chain chain;                  // world frame: chain.base is the robot's base pose (insertion applied)
    std::vector<double> centers;  // spheres (m, 3), mm, world frame
    std::vector<double> radii;    // (m,), mm: obstacle radius plus the links' capsule radius
    std::vector<const MeshField*> fields;  // meshes (caller-owned, alive as long as the ConfigSpace), world frame
    double link_radius = 0.0;     // capsule radius of every link against the meshes, mm
    std::vector<double> lo, hi;   // joint limits (n), rad
    std::vector<double> reach;    // R_j (n), mm per rad
    double required_mm = 0.0;     // clearance a valid configuration keeps, mm
    double sweep_tol_mm = 0.25;   // sets the edges' first intervals with required_mm, mm
};

// Scratch memory of one thread's checks (grown to the chain's size on first use).
struct EdgeWork {
    std::vector<double> pts;  // joint points, (n + 1) * 3
    std::vector<double> q;    // one configuration, n
    std::vector<double> c;    // an edge's first clearances, (initial + 1)
};

// The smallest capsule clearance of configuration q (n), mm (+inf without obstacles).
double config_clearance(const ConfigSpace& cs, const double* q, EdgeWork& work) noexcept;
// Whether edge a -> b (n each) is inside the limits and certified clear of required_mm, starting from at most
// `initial` (>= 1) intervals.
bool edge_valid(const ConfigSpace& cs, const double* a, const double* b, int initial, EdgeWork& work) noexcept;

// The batches, split over `threads` (snakeik/batch.hpp): row i of each equals the one-row call.
void config_clearance_batch(const ConfigSpace& cs, std::size_t count, const double* q, double* out,
                            std::size_t threads);
void edges_valid_batch(const ConfigSpace& cs, std::size_t count, const double* a, const double* b, int initial,
                       std::uint8_t* out, std::size_t threads);

}  // namespace snakeik
