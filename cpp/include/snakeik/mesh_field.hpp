// A conservative signed-distance field of a mesh: lower bounds of the clearance in about a microsecond.
//
// Nodes of a regular grid of spacing s (covering the mesh's box plus a margin) store a lower bound
// L(g) <= sd(g) of the mesh's signed distance (snakeik/mesh.hpp), rounded down to float: the exact
// value at every node that may lie within `band_mm` of the surface, a Lipschitz bound from a coarser
// exact grid elsewhere.  Since sd is 1-Lipschitz,
//
//     sd(p) >= max over the 8 corners g of p's cell of  L(g) - |p - g|          (p in the grid)
//     sd(p) >= bound(q) - |p - q|,  q the point of the grid's box nearest p     (p outside it)
//     sd(p) >= distance from p to the mesh's box                                (p outside that box;
//                                                                                 not for Free meshes)
//
// and along a capsule's axis the bound between two samples x_i, x_j is the lower of the two cones,
// (B_i + B_j - |x_i - x_j|) / 2; starting from the two ends, the intervals that could hold the minimum
// are halved until their bound is within the slack s / 2 of the least sample bound.  The result is never
// above the exact clearance.  Where the clearance is below band_mm it is at most error_mm() below it:
// sqrt(3) s / 2 (a cell's centre to its nearest corner) plus the slack s / 2.
#pragma once

#include <cstddef>
#include <limits>
#include <vector>

#include "snakeik/mesh.hpp"

namespace snakeik {

class MeshField {
public:
    // spacing_mm > 0: the grid spacing; margin_mm >= 0: how far beyond the mesh's box the grid reaches;
    // band_mm > 0: nodes whose |sd| may be below this get exact values.  Throws std::invalid_argument for
    // a non-positive spacing or band, a negative margin, or a grid of more than 64 million nodes.
    MeshField(const Mesh& mesh, double spacing_mm, double margin_mm, double band_mm);

    double spacing_mm() const noexcept { return s_; }
    double band_mm() const noexcept { return band_; }
    std::size_t node_count() const noexcept { return values_.size(); }
    std::size_t exact_nodes() const noexcept { return exact_nodes_; }
    // The most the capsule bound is below the exact clearance where that is below band_mm, mm.
    double error_mm() const noexcept;

    // A lower bound of the mesh's signed distance at p, mm.
    double lower_bound(const double* p) const noexcept;
    // A lower bound of sd along [a, b] from the mesh's box alone: the segment's distance to the box when it
    // is wholly outside it, else (and for a Free mesh) -inf, mm.
    double box_bound(const double* a, const double* b) const noexcept;
    // Whether the segment [a, b] lies in the grid's box (where the bounds are tight near the surface).
    bool covers(const double* a, const double* b) const noexcept;
    // A lower bound of the capsule clearance min over [a, b] of sd - radius, mm (never above the exact).
    // ceiling: a caller taking a minimum with a value it already has; the search stops refining once the
    // bound is known to be above it (the result is then a valid, looser bound, still above the ceiling).
    double capsule_lower_bound(const double* a, const double* b, double radius,
                               double ceiling = std::numeric_limits<double>::infinity()) const noexcept;

private:
    double at_node(std::size_t i, std::size_t j, std::size_t k) const noexcept {
        return static_cast<double>(values_[(i * n_[1] + j) * n_[2] + k]);
    }
    double lo_[3];
    double mesh_lo_[3], mesh_hi_[3];  // the mesh's box
    bool obstacle_outside_;           // a Free mesh: the outside of the surface is obstacle
    double s_, band_;
    std::size_t n_[3];
    std::vector<float> values_;
    std::size_t exact_nodes_ = 0;
};

// The smallest lower bound over the k - 1 capsules between consecutive points pts (k, 3) and every field
// (the Teleop guard's clearance of the meshes).
double field_min_clearance(const MeshField* const* fields, std::size_t count, const double* pts, std::size_t k,
                           double radius) noexcept;

// The batch: chains (count, k, 3) -> out (count, k - 1) capsule lower bounds (a loop over the one-capsule bound).
void field_clearance_batch(const MeshField& field, std::size_t count, std::size_t k, const double* chains,
                           double radius, double* out, std::size_t threads);

}  // namespace snakeik
