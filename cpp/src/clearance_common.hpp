// The smallest clearance of a chain's link capsules to a scene of spheres and meshes, as the exact searches
// score it (exact_search.cpp: criterion "clearance" of the 2/4-link search; exact_long.cpp: the 2n-link
// solver): Python's snakeik.ik.redundancy.min_clearance with bound=True.  Internal: not installed.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "snakeik/geometry.hpp"
#include "snakeik/mesh.hpp"

namespace snakeik {
namespace detail {

// The smallest signed clearance between the `links` capsules pts[i] -> pts[i + 1] (pts (links + 1, 3) mm, the
// base frame) of radius link_radius and the spheres (centers (spheres, 3), radii (spheres,) mm: exact) and
// the meshes (their fields' lower bounds where given; nullptr: none), mm; +inf without obstacles.  Coordinates
// or radii beyond 2^500 mm are scaled by a power of two first (no overflow).  A caller that only compares
// against `cutoff`: once the spheres' clearance is known to be <= cutoff the meshes are skipped (-inf).
inline double obstacle_min_clearance(const double* pts, int links, const double* centers, const double* radii,
                                     std::size_t spheres, double link_radius, const MeshSet* meshes,
                                     double cutoff = -std::numeric_limits<double>::infinity()) noexcept {
    constexpr double inf = std::numeric_limits<double>::infinity();
    const bool has_meshes = meshes != nullptr && meshes->count > 0;
    if (spheres == 0 && !has_meshes) return inf;
    double near = inf;
    if (spheres > 0) {
        double big = std::fabs(link_radius);
        for (int k = 0; k < 3 * (links + 1); ++k) big = std::max(big, std::fabs(pts[k]));
        for (std::size_t j = 0; j < spheres; ++j) {
            big = std::max(big, std::fabs(radii[j]));
            for (int k = 0; k < 3; ++k) big = std::max(big, std::fabs(centers[3 * j + k]));
        }
        near = capsule_sphere_min_clearance(pts, static_cast<std::size_t>(links), spheres, centers, radii,
                                            link_radius, distance_scale(big));
    }
    if (!has_meshes) return near;
    if (near <= cutoff) return -inf;
    return std::min(near, mesh_min_clearance(*meshes, pts, static_cast<std::size_t>(links + 1), link_radius,
                                             cutoff));
}

}  // namespace detail
}  // namespace snakeik
