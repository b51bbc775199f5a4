// Distance geometry of the collision checks (Python's snakeik.model.geometry), mm.
//
// capsule_sphere_clearance: the signed clearance of every link capsule of chains to every sphere, |closest
// point of the link's axis - centre| - radius - link radius (a link shorter than 1e-12 mm counts as its first
// point); coordinates or radii beyond 2^500 mm are scaled by an exact power of two first, as Python does, so
// no square overflows.  point_polyline_distance: each point's distance to a polyline, exact (the smallest
// point-segment distance), with groups of 16 segments pruned by bounding balls.  No exception, no allocation
// beyond the polyline's group table (one vector per call).
#pragma once

#include <cstddef>

namespace snakeik {

// pts (count, k, 3) chains of k >= 2 points, centers (m, 3), radii (m,): out (count, k - 1, m).
void capsule_sphere_clearance_batch(std::size_t count, std::size_t k, const double* pts, std::size_t m,
                                    const double* centers, const double* radii, double link_radius, double* out,
                                    std::size_t threads);

// The smallest of those clearances for one chain: pts (links + 1, 3), +inf without spheres.  `scale`: a power
// of two the coordinates and radii are divided by first and the result multiplied back by (distance_scale of
// the largest magnitude involved; 1: none, for callers whose inputs are bounded far below 2^500 mm).
double capsule_sphere_min_clearance(const double* pts, std::size_t links, std::size_t m, const double* centers,
                                    const double* radii, double link_radius, double scale = 1.0) noexcept;

// The power of two that brings a magnitude beyond 2^500 down to <= 2 (Python's geometry._scale_of), else 1.
double distance_scale(double max_magnitude) noexcept;

// points (N, 3), curve (M, 3) with M >= 1: out (N,) distances to the polyline (to its point for M = 1).
void point_polyline_distance(std::size_t N, const double* points, std::size_t M, const double* curve, double* out);

}  // namespace snakeik
