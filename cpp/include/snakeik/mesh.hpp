// Triangle-mesh obstacles (organs, lumens from patient images) and the signed clearance of capsule links.
//
// A Mesh holds vertices (mm) and triangles, an axis-aligned bounding-box hierarchy over the triangles
// (median split, built once) and, for a closed surface, the angle-weighted pseudonormals of its faces,
// edges and vertices (Baerentzen & Aanaes 2005), which decide inside from outside at the closest feature:
// for a closed, consistently oriented (outward) triangle surface, a point p with closest surface point c
// is inside iff (p - c) . n < 0, n the pseudonormal of the feature (face, edge or vertex) that holds c.
//
// Signed distance sd(x): > 0 in free space, < 0 in the obstacle, |sd| the distance to the surface (mm).
//   Solid   (a closed organ): the inside is obstacle.
//   Free    (a closed lumen): the inside is free space, the outside obstacle.
//   Surface (any surface, e.g. an open tube): only the surface itself; sd is the unsigned distance.
// The clearance of a capsule (segment [a, b] swept by a ball of radius r) is min over x in [a, b] of
// sd(x) - r: the surface gap when it is clear, minus the deepest penetration of its axis minus r when not.
//
// Queries do not allocate, throw or lock; a Mesh is immutable after construction and may be shared by
// threads.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace snakeik {

enum class MeshInterior : int {
    Surface = 0,  // the surface only (an open or closed surface): unsigned distance
    Solid = 1,    // closed, outward oriented; its inside is obstacle (an organ)
    Free = 2,     // closed, outward oriented; its inside is free space (a lumen), the outside is obstacle
};

// The exact path's tolerance on a penetration depth, mm (a clear capsule's gap is exact to rounding).
inline constexpr double kMeshDepthTolMm = 1e-6;
// Distances below this count as touching the surface (the sign is then found along the segment), mm.
inline constexpr double kMeshTouchMm = 1e-9;
// Bound on the signed-distance evaluations of one penetration-depth search; when it is reached the
// answer is the search's upper bound on the depth (still conservative, not exact).
inline constexpr int kMeshDepthEvaluations = 4096;

class Mesh {
public:
    // vertices (vertex_count, 3) mm, faces (face_count, 3) vertex indices, counter-clockwise seen from
    // outside for Solid and Free.  Throws std::invalid_argument, naming the first offence, for: no face,
    // a non-finite vertex, a face index outside [0, vertex_count), a face repeating a vertex; and for
    // Solid and Free: an edge not shared by exactly two faces traversing it in opposite directions
    // (the surface is not closed, not manifold or not consistently oriented), or a negative enclosed
    // volume (faces oriented inward).
    Mesh(const double* vertices, std::size_t vertex_count, const std::int64_t* faces, std::size_t face_count,
         MeshInterior interior);

    std::size_t vertex_count() const noexcept { return vertices_.size() / 3; }
    std::size_t face_count() const noexcept { return faces_.size() / 3; }
    MeshInterior interior() const noexcept { return interior_; }
    // Enclosed volume by the divergence theorem, mm^3 (meaningful for a closed surface; > 0 outward).
    double volume() const noexcept;

    // Distance from p to the surface, mm; writes the closest surface point to point[3] (may be null).
    double closest_point(const double* p, double* point) const noexcept;
    // Signed distance of point p (see above), mm.
    double signed_distance(const double* p) const noexcept;
    // The same, starting the search from face `hint` (a nearby point's; -1: none), which it updates.
    double signed_distance_from(const double* p, std::int32_t& hint) const noexcept;
    // The box of the vertices, mm.
    void bounds(double* lo, double* hi) const noexcept;
    // Distance between segment [a, b] and the surface, mm (0 when they meet).  tolerance_mm > 0 lets the
    // search stop early: the answer is then a lower bound at most tolerance_mm below the distance.
    double segment_distance(const double* a, const double* b, double tolerance_mm) const noexcept;
    // Signed clearance of the capsule [a, b] with radius `radius` (mm).  tolerance_mm = 0: exact (the gap of
    // a clear capsule exact, a penetration depth within kMeshDepthTolMm); tolerance_mm > 0: the fast,
    // conservative path, at most tolerance_mm below the exact clearance and never above it.
    // cutoff: a caller that only needs to know whether the clearance exceeds `cutoff` (a search comparing
    // candidates) may pass it; once the capsule is found within it the search stops and returns -inf.
    // relative: the conservative path may also be this fraction of the distance low (a far link needs less
    // precision); the answer is then at most tolerance_mm + relative * distance below the exact clearance.
    // known_free: the caller knows the whole segment is in free space (a positive lower bound of its
    // clearance): no side test is needed.
    double capsule_clearance(const double* a, const double* b, double radius, double tolerance_mm,
                             double cutoff = -std::numeric_limits<double>::infinity(), double relative = 0.0,
                             bool known_free = false) const noexcept;

    struct Node {
        double lo[3], hi[3];
        // an oriented box too: rows of rot are its axes, centre c, half extents e (tighter on a tilted patch)
        double rot[9], c[3], e[3];
        std::int32_t first;  // leaf: first index into order_; inner: index of the left child (right = first + 1)
        std::int32_t count;  // leaf: number of faces (> 0); inner: 0
    };

private:
    struct Hit {
        double dist_sq;
        double point[3];
        std::int32_t face;
        int feature;  // 0 face, 1..3 vertex k-1, 4..6 edge (k-4, k-3 mod 3)
    };
    void build_tree();
    void fit_oriented_box(std::int32_t first, std::int32_t last, Node& n) const;
    void build_normals();
    struct SegmentHit {
        double dist;   // mm: the distance, or a lower bound within the tolerance
        double found;  // mm: the distance to the nearest triangle found (an upper bound of the distance)
        double t;      // parameter of the segment's closest point on that triangle
        std::int32_t face;
    };
    Hit nearest(const double* p, std::int32_t hint) const noexcept;  // hint: a face to start from, or -1
    // stop_at: return as soon as a triangle within this distance is found (0: search to the end)
    SegmentHit segment_nearest(const double* a, const double* b, double tolerance_mm, double stop_at,
                               double relative) const noexcept;
    double sign_at(const double* p, const Hit& h) const noexcept;  // +1 free side, -1 obstacle side
    double max_depth(const double* a, const double* b, double tol) const noexcept;

    std::vector<double> vertices_;
    std::vector<std::int64_t> faces_;
    MeshInterior interior_;
    std::vector<Node> nodes_;
    std::vector<std::int32_t> order_;
    std::vector<double> face_normal_;    // (F, 3) unit
    std::vector<double> edge_normal_;    // (F, 3 edges, 3): sum of the two adjacent faces' unit normals
    std::vector<double> vertex_normal_;  // (V, 3): angle-weighted sum of the incident faces' unit normals
    std::vector<double> face_ball_;      // (F, 4): a ball holding each face (centroid, radius), for quick bounds
};

// Meshes as a search sees them: caller-owned, read during a call, in the frame of the chain's points.
class MeshField;
inline constexpr std::size_t kMeshSetMaxPoints = 33;  // a chain of up to 32 links
struct MeshSet {
    const Mesh* const* meshes = nullptr;
    std::size_t count = 0;
    double tolerance_mm = 0.0;  // 0: exact; > 0: the conservative path (see Mesh::capsule_clearance)
    // optional, one per mesh: conservative distance fields (mesh_field.hpp), used instead of the tree
    const MeshField* const* fields = nullptr;
    // the meshes' frame from the points' frame (x_mesh = R x + t, row-major R), when they differ
    bool moved = false;
    double rotation[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    double translation[3] = {0, 0, 0};
};

// The smallest signed clearance of the k - 1 capsules of radius `radius` between consecutive points
// pts (k <= kMeshSetMaxPoints, 3; in the points' frame) and every mesh of `set`, mm (+inf without meshes).  With a finite cutoff it returns -inf
// as soon as one capsule is known to be within it (the caller only compares against the cutoff).
double mesh_min_clearance(const MeshSet& set, const double* pts, std::size_t k, double radius,
                          double cutoff = -std::numeric_limits<double>::infinity()) noexcept;

// The batches (a loop over the one-item query, optionally split over threads, see snakeik/batch.hpp):
// points (count, 3) -> out (count,) signed distances, mm;
void signed_distance_batch(const Mesh& mesh, std::size_t count, const double* points, double* out,
                           std::size_t threads);
// chains (count, k, 3): polylines of k points (a chain's joint points) -> out (count, k - 1): the signed
// clearance of each of the k - 1 capsules of radius `radius`, mm (tolerance_mm, relative: as in capsule_clearance).
void polyline_clearance_batch(const Mesh& mesh, std::size_t count, std::size_t k, const double* chains,
                              double radius, double tolerance_mm, double* out, std::size_t threads,
                              double relative = 0.0);

}  // namespace snakeik
