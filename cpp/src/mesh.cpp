// Triangle-mesh obstacles: the bounding-box hierarchy, closest points, pseudonormal signs and the capsule
// clearance (see snakeik/mesh.hpp and docs/anatomy.md, "Clearance against meshes").
#include "snakeik/mesh.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <tuple>

#include "snakeik/batch.hpp"
#include "snakeik/mesh_field.hpp"

namespace snakeik {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kLeafFaces = 4;
constexpr int kStack = 128;  // traversal stack; the median-split tree is at most ~log2(F) + 1 deep
constexpr double kFarRelative = 0.1;  // the search's slack for links beyond a field's band: 10 % of the distance

inline void sub(const double* a, const double* b, double* o) noexcept {
    o[0] = a[0] - b[0], o[1] = a[1] - b[1], o[2] = a[2] - b[2];
}
inline double dot(const double* a, const double* b) noexcept { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline void cross(const double* a, const double* b, double* o) noexcept {
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}
inline double clamp01(double v) noexcept { return v < 0.0 ? 0.0 : (v > 1.0 ? 1.0 : v); }
inline double dist_sq(const double* a, const double* b) noexcept {
    double d[3];
    sub(a, b, d);
    return dot(d, d);
}
// Closest point of segment [a, a + ab] to p: the parameter in [0, 1].
inline double segment_param(const double* a, const double* ab, const double* p) noexcept {
    const double den = dot(ab, ab);
    if (!(den > 0.0)) return 0.0;
    double ap[3];
    sub(p, a, ap);
    return clamp01(dot(ap, ab) / den);
}
inline double point_segment_sq(const double* p, const double* a, const double* b, double* out) noexcept {
    double ab[3];
    sub(b, a, ab);
    const double t = segment_param(a, ab, p);
    for (int k = 0; k < 3; ++k) out[k] = a[k] + t * ab[k];
    return dist_sq(p, out);
}

// Closest point of triangle (A, B, C) to p (Ericson, Real-Time Collision Detection, 5.1.5), with the
// feature holding it: 0 the face, 1..3 vertex A, B, C, 4 edge AB, 5 edge BC, 6 edge CA.  Degenerate
// triangles (a zero-length edge or collinear vertices) fall back to their edges.
double closest_on_triangle(const double* p, const double* A, const double* B, const double* C, double* out,
                           int& feature) noexcept {
    double ab[3], ac[3], ap[3];
    sub(B, A, ab), sub(C, A, ac), sub(p, A, ap);
    const double d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0.0 && d2 <= 0.0) {
        std::copy(A, A + 3, out), feature = 1;
        return dist_sq(p, out);
    }
    double bp[3];
    sub(p, B, bp);
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0.0 && d4 <= d3) {
        std::copy(B, B + 3, out), feature = 2;
        return dist_sq(p, out);
    }
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 && d1 - d3 > 0.0) {
        const double v = d1 / (d1 - d3);
        for (int k = 0; k < 3; ++k) out[k] = A[k] + v * ab[k];
        feature = 4;
        return dist_sq(p, out);
    }
    double cp[3];
    sub(p, C, cp);
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0.0 && d5 <= d6) {
        std::copy(C, C + 3, out), feature = 3;
        return dist_sq(p, out);
    }
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 && d2 - d6 > 0.0) {
        const double w = d2 / (d2 - d6);
        for (int k = 0; k < 3; ++k) out[k] = A[k] + w * ac[k];
        feature = 6;
        return dist_sq(p, out);
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 && (d4 - d3) + (d5 - d6) > 0.0) {
        const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        for (int k = 0; k < 3; ++k) out[k] = B[k] + w * (C[k] - B[k]);
        feature = 5;
        return dist_sq(p, out);
    }
    const double den = va + vb + vc;
    if (den > 0.0 && va >= 0.0 && vb >= 0.0 && vc >= 0.0) {
        const double v = vb / den, w = vc / den;
        for (int k = 0; k < 3; ++k) out[k] = A[k] + v * ab[k] + w * ac[k];
        feature = 0;
        return dist_sq(p, out);
    }
    // degenerate triangle: the nearest of its three edges
    const double* ends[3][2] = {{A, B}, {B, C}, {C, A}};
    double best = kInf, tmp[3];
    for (int e = 0; e < 3; ++e) {
        const double d = point_segment_sq(p, ends[e][0], ends[e][1], tmp);
        if (d < best) best = d, std::copy(tmp, tmp + 3, out), feature = 4 + e;
    }
    return best;
}

// Squared distance between segments [p1, q1] and [p2, q2] (Ericson 5.1.9); for (nearly) parallel
// segments the four endpoint-to-segment distances are taken too, so the minimum is exact.
double segment_segment_sq(const double* p1, const double* q1, const double* p2, const double* q2,
                          double& s_out) noexcept {
    double d1[3], d2[3], r[3];
    sub(q1, p1, d1), sub(q2, p2, d2), sub(p1, p2, r);
    const double a = dot(d1, d1), e = dot(d2, d2), f = dot(d2, r);
    double s = 0.0, t = 0.0;
    bool parallel = false;
    if (a <= 0.0 && e <= 0.0) {
        s = t = 0.0;
    } else if (a <= 0.0) {
        t = clamp01(f / e);
    } else {
        const double c = dot(d1, r);
        if (e <= 0.0) {
            s = clamp01(-c / a);
        } else {
            const double b = dot(d1, d2), den = a * e - b * b;
            parallel = !(den > 1e-12 * a * e);
            s = parallel ? 0.0 : clamp01((b * f - c * e) / den);
            t = (b * s + f) / e;
            if (t < 0.0) {
                t = 0.0, s = clamp01(-c / a);
            } else if (t > 1.0) {
                t = 1.0, s = clamp01((b - c) / a);
            }
        }
    }
    double c1[3], c2[3];
    for (int k = 0; k < 3; ++k) c1[k] = p1[k] + s * d1[k], c2[k] = p2[k] + t * d2[k];
    double best = dist_sq(c1, c2);
    s_out = s;
    if (parallel) {
        double tmp[3];
        const double cand[4] = {point_segment_sq(p1, p2, q2, tmp), point_segment_sq(q1, p2, q2, tmp),
                                point_segment_sq(p2, p1, q1, tmp), point_segment_sq(q2, p1, q1, tmp)};
        const double params[4] = {0.0, 1.0, segment_param(p1, d1, p2), segment_param(p1, d1, q2)};
        for (int i = 0; i < 4; ++i)
            if (cand[i] < best) best = cand[i], s_out = params[i];
    }
    return best;
}

// Whether segment [a, b] meets triangle (A, B, C) (Moller-Trumbore, both sides), and where (t_out).
bool segment_hits_triangle(const double* a, const double* b, const double* A, const double* B, const double* C,
                           double& t_out) noexcept {
    double dir[3], e1[3], e2[3], pv[3], tv[3], qv[3];
    sub(b, a, dir), sub(B, A, e1), sub(C, A, e2);
    cross(dir, e2, pv);
    const double det = dot(e1, pv);
    if (!(std::fabs(det) > 0.0)) return false;  // parallel: the edge distances decide
    const double inv = 1.0 / det;
    sub(a, A, tv);
    const double u = dot(tv, pv) * inv;
    if (u < 0.0 || u > 1.0) return false;
    cross(tv, e1, qv);
    const double v = dot(dir, qv) * inv;
    if (v < 0.0 || u + v > 1.0) return false;
    const double t = dot(e2, qv) * inv;
    t_out = t;
    return t >= 0.0 && t <= 1.0;
}

// Squared distance between segment [a, b] and triangle (A, B, C); t_out: the parameter of the closest
// point of the segment.
double segment_triangle_sq(const double* a, const double* b, const double* A, const double* B, const double* C,
                           double& t_out) noexcept {
    if (segment_hits_triangle(a, b, A, B, C, t_out)) return 0.0;
    // apart: the minimum lies at a segment end or on a triangle edge
    double tmp[3], s = 0.0;
    int feature = 0;
    double best = closest_on_triangle(a, A, B, C, tmp, feature);
    t_out = 0.0;
    const double at_b = closest_on_triangle(b, A, B, C, tmp, feature);
    if (at_b < best) best = at_b, t_out = 1.0;
    const double* edges[3][2] = {{A, B}, {B, C}, {C, A}};
    for (const auto& e : edges) {
        const double d = segment_segment_sq(a, b, e[0], e[1], s);
        if (d < best) best = d, t_out = s;
    }
    return best;
}

inline double box_point_sq(const Mesh::Node& n, const double* p) noexcept {
    double s = 0.0;
    for (int k = 0; k < 3; ++k) {
        const double g = std::max({n.lo[k] - p[k], 0.0, p[k] - n.hi[k]});
        s += g * g;
    }
    return s;
}

// The distance from segment a + t (b - a), t in [0, 1], to a box: the squared distance is a convex,
// piecewise quadratic function of t whose pieces end where a coordinate crosses a face plane of the box;
// on each piece the active axes are fixed and the minimum is in closed form.
inline double box_segment_distance(const double* lo, const double* hi, const double* a, const double* ab) noexcept {
    double cuts[8];
    int nc = 0;
    cuts[nc++] = 0.0, cuts[nc++] = 1.0;
    for (int k = 0; k < 3; ++k) {
        if (ab[k] == 0.0) continue;
        for (const double plane : {lo[k], hi[k]}) {
            const double t = (plane - a[k]) / ab[k];
            if (t > 0.0 && t < 1.0) cuts[nc++] = t;
        }
    }
    for (int i = 1; i < nc; ++i)  // insertion sort of at most 8 values
        for (int j = i; j > 0 && cuts[j - 1] > cuts[j]; --j) std::swap(cuts[j - 1], cuts[j]);
    double best = kInf;
    for (int i = 0; i + 1 < nc; ++i) {
        // the active axes of the piece (cuts[i], cuts[i + 1]) and their gaps c + s t
        const double tm = 0.5 * (cuts[i] + cuts[i + 1]);
        double cs = 0.0, ss = 0.0;
        double c[3] = {0, 0, 0}, sl[3] = {0, 0, 0};
        for (int k = 0; k < 3; ++k) {
            const double x = a[k] + tm * ab[k];
            if (x < lo[k]) c[k] = lo[k] - a[k], sl[k] = -ab[k];
            else if (x > hi[k]) c[k] = a[k] - hi[k], sl[k] = ab[k];
            cs += c[k] * sl[k], ss += sl[k] * sl[k];
        }
        double t = ss > 0.0 ? -cs / ss : tm;
        t = t < cuts[i] ? cuts[i] : (t > cuts[i + 1] ? cuts[i + 1] : t);
        double f = 0.0;
        for (int k = 0; k < 3; ++k) {
            const double g = c[k] + sl[k] * t;
            f += g * g;
        }
        best = std::min(best, f);
        if (best == 0.0) break;
    }
    return std::sqrt(best);
}

// What the tree search knows of its segment: the ends, the direction, its box, midpoint and half length.
struct Segment {
    const double* a;
    const double* b;
    double ab[3], lo[3], hi[3], mid[3], half;
    Segment(const double* a_, const double* b_) noexcept : a(a_), b(b_) {
        for (int k = 0; k < 3; ++k) {
            ab[k] = b[k] - a[k];
            lo[k] = std::min(a[k], b[k]);
            hi[k] = std::max(a[k], b[k]);
            mid[k] = 0.5 * (a[k] + b[k]);
        }
        half = 0.5 * std::sqrt(dot(ab, ab));
    }
};

// A cheap lower bound on the segment-box distance: the larger of the gap between the two boxes and the
// midpoint's distance to the box less the half length.
inline double box_segment_quick(const Mesh::Node& n, const Segment& s) noexcept {
    double g = 0.0;
    for (int k = 0; k < 3; ++k) {
        const double d = std::max({n.lo[k] - s.hi[k], 0.0, s.lo[k] - n.hi[k]});
        g += d * d;
    }
    return std::max(std::sqrt(g), std::sqrt(box_point_sq(n, s.mid)) - s.half);
}

// The segment-box distance bound the search prunes by: the quick bound when it already prunes (>= limit),
// else the exact distance.
inline double box_segment_bound(const Mesh::Node& n, const Segment& s, double limit) noexcept {
    const double quick = box_segment_quick(n, s);
    if (quick >= limit) return quick;
    // the exact distance to the oriented box: the segment in the box's frame
    double a[3], ab[3], lo[3], hi[3];
    for (int r = 0; r < 3; ++r) {
        const double* R = n.rot + 3 * r;
        a[r] = R[0] * (s.a[0] - n.c[0]) + R[1] * (s.a[1] - n.c[1]) + R[2] * (s.a[2] - n.c[2]);
        ab[r] = R[0] * s.ab[0] + R[1] * s.ab[1] + R[2] * s.ab[2];
        lo[r] = -n.e[r], hi[r] = n.e[r];
    }
    return std::max(quick, box_segment_distance(lo, hi, a, ab));
}

// The eigenvectors of a symmetric 3x3 matrix (cyclic Jacobi): rows of v.
void symmetric_axes(double m[3][3], double v[3][3]) noexcept {
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) v[i][j] = i == j ? 1.0 : 0.0;
    for (int sweep = 0; sweep < 32; ++sweep) {
        const double off = m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2];
        if (!(off > 1e-30 * (m[0][0] * m[0][0] + m[1][1] * m[1][1] + m[2][2] * m[2][2]) + 1e-300)) break;
        for (int p = 0; p < 2; ++p)
            for (int q = p + 1; q < 3; ++q) {
                if (m[p][q] == 0.0) continue;
                const double theta = 0.5 * (m[q][q] - m[p][p]) / m[p][q];
                const double t = (theta >= 0.0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
                const double c = 1.0 / std::sqrt(t * t + 1.0), sn = t * c;
                for (int k = 0; k < 3; ++k) {  // m = J^T m J
                    const double mkp = m[k][p], mkq = m[k][q];
                    m[k][p] = c * mkp - sn * mkq, m[k][q] = sn * mkp + c * mkq;
                }
                for (int k = 0; k < 3; ++k) {
                    const double mpk = m[p][k], mqk = m[q][k];
                    m[p][k] = c * mpk - sn * mqk, m[q][k] = sn * mpk + c * mqk;
                }
                for (int k = 0; k < 3; ++k) {  // rows of v are the axes
                    const double vp = v[p][k], vq = v[q][k];
                    v[p][k] = c * vp - sn * vq, v[q][k] = sn * vp + c * vq;
                }
            }
    }
}

// The squared distance from p to a node: the larger of its axis-aligned and its oriented box's.
inline double node_point_sq(const Mesh::Node& n, const double* p) noexcept {
    double o = 0.0;
    for (int r = 0; r < 3; ++r) {
        const double* R = n.rot + 3 * r;
        const double x = R[0] * (p[0] - n.c[0]) + R[1] * (p[1] - n.c[1]) + R[2] * (p[2] - n.c[2]);
        const double g = std::fabs(x) - n.e[r];
        if (g > 0.0) o += g * g;
    }
    return std::max(o, box_point_sq(n, p));
}

struct Interval {
    double t0, t1, h0, h1, ub;
    bool operator<(const Interval& o) const noexcept { return ub < o.ub; }
};

std::string face_text(std::size_t f) { return "face " + std::to_string(f); }

}  // namespace

Mesh::Mesh(const double* vertices, std::size_t vertex_count, const std::int64_t* faces, std::size_t face_count,
           MeshInterior interior)
    : vertices_(vertices, vertices + 3 * vertex_count), faces_(faces, faces + 3 * face_count), interior_(interior) {
    if (face_count == 0) throw std::invalid_argument("the mesh has no triangles");
    if (face_count > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max() / 2))
        throw std::invalid_argument("the mesh has too many triangles");
    for (std::size_t i = 0; i < vertices_.size(); ++i)
        if (!std::isfinite(vertices_[i]))
            throw std::invalid_argument("vertex " + std::to_string(i / 3) + " is not finite (NaN or inf)");
    const auto nv = static_cast<std::int64_t>(vertex_count);
    for (std::size_t f = 0; f < face_count; ++f) {
        const std::int64_t* t = &faces_[3 * f];
        for (int k = 0; k < 3; ++k)
            if (t[k] < 0 || t[k] >= nv)
                throw std::invalid_argument(face_text(f) + " refers to vertex " + std::to_string(t[k]) +
                                            ", outside [0, " + std::to_string(nv) + ")");
        if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0])
            throw std::invalid_argument(face_text(f) + " repeats a vertex");
    }
    build_tree();
    if (interior_ != MeshInterior::Surface) {
        build_normals();
        if (!(volume() > 0.0))
            throw std::invalid_argument("the closed surface encloses a volume <= 0 (faces oriented inward?)");
    }
}

double Mesh::volume() const noexcept {
    double v = 0.0, c[3];
    for (std::size_t f = 0; f < face_count(); ++f) {
        const double* A = &vertices_[3 * faces_[3 * f]];
        cross(&vertices_[3 * faces_[3 * f + 1]], &vertices_[3 * faces_[3 * f + 2]], c);
        v += dot(A, c);
    }
    return v / 6.0;
}

void Mesh::build_tree() {
    const std::size_t nf = face_count();
    std::vector<double> cen(3 * nf);
    for (std::size_t f = 0; f < nf; ++f)
        for (int k = 0; k < 3; ++k)
            cen[3 * f + k] = (vertices_[3 * faces_[3 * f] + k] + vertices_[3 * faces_[3 * f + 1] + k] +
                              vertices_[3 * faces_[3 * f + 2] + k]) /
                             3.0;
    face_ball_.resize(4 * nf);
    for (std::size_t f = 0; f < nf; ++f) {
        double r2 = 0.0;
        for (int j = 0; j < 3; ++j) r2 = std::max(r2, dist_sq(&cen[3 * f], &vertices_[3 * faces_[3 * f + j]]));
        for (int k = 0; k < 3; ++k) face_ball_[4 * f + k] = cen[3 * f + k];
        face_ball_[4 * f + 3] = std::sqrt(r2) * (1.0 + 1e-12) + 1e-12;  // rounded outward: a true bound
    }
    order_.resize(nf);
    std::iota(order_.begin(), order_.end(), 0);
    nodes_.clear();
    nodes_.reserve(2 * nf / kLeafFaces + 2);
    nodes_.push_back(Node{});
    // (node, first, last) to split; children are appended in pairs
    std::vector<std::tuple<std::int32_t, std::int32_t, std::int32_t>> todo{{0, 0, static_cast<std::int32_t>(nf)}};
    while (!todo.empty()) {
        const auto [id, first, last] = todo.back();
        todo.pop_back();
        Node n{};
        double clo[3] = {kInf, kInf, kInf}, chi[3] = {-kInf, -kInf, -kInf};
        for (int k = 0; k < 3; ++k) n.lo[k] = kInf, n.hi[k] = -kInf;
        for (std::int32_t i = first; i < last; ++i) {
            const std::size_t f = static_cast<std::size_t>(order_[static_cast<std::size_t>(i)]);
            for (int j = 0; j < 3; ++j)
                for (int k = 0; k < 3; ++k) {
                    const double x = vertices_[3 * faces_[3 * f + j] + k];
                    n.lo[k] = std::min(n.lo[k], x), n.hi[k] = std::max(n.hi[k], x);
                }
            for (int k = 0; k < 3; ++k) clo[k] = std::min(clo[k], cen[3 * f + k]), chi[k] = std::max(chi[k], cen[3 * f + k]);
        }
        fit_oriented_box(first, last, n);
        if (last - first <= kLeafFaces) {
            n.first = first, n.count = last - first;
            nodes_[static_cast<std::size_t>(id)] = n;
            continue;
        }
        int axis = 0;
        for (int k = 1; k < 3; ++k)
            if (chi[k] - clo[k] > chi[axis] - clo[axis]) axis = k;
        const std::int32_t mid = first + (last - first) / 2;
        std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + last,
                         [&cen, axis](std::int32_t x, std::int32_t y) {
                             return cen[3 * static_cast<std::size_t>(x) + static_cast<std::size_t>(axis)] <
                                    cen[3 * static_cast<std::size_t>(y) + static_cast<std::size_t>(axis)];
                         });
        n.first = static_cast<std::int32_t>(nodes_.size()), n.count = 0;
        nodes_[static_cast<std::size_t>(id)] = n;
        nodes_.push_back(Node{}), nodes_.push_back(Node{});
        todo.emplace_back(n.first, first, mid);
        todo.emplace_back(n.first + 1, mid, last);
    }
}

void Mesh::fit_oriented_box(std::int32_t first, std::int32_t last, Node& n) const {
    // the principal axes of the faces' corners, their extents along them (a box that holds every corner)
    double mean[3] = {0, 0, 0}, cov[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    double count = 0.0;
    for (std::int32_t i = first; i < last; ++i) {
        const std::size_t f = static_cast<std::size_t>(order_[static_cast<std::size_t>(i)]);
        for (int j = 0; j < 3; ++j) {
            const double* p = &vertices_[3 * faces_[3 * f + j]];
            for (int k = 0; k < 3; ++k) mean[k] += p[k];
            count += 1.0;
        }
    }
    for (int k = 0; k < 3; ++k) mean[k] /= count;
    for (std::int32_t i = first; i < last; ++i) {
        const std::size_t f = static_cast<std::size_t>(order_[static_cast<std::size_t>(i)]);
        for (int j = 0; j < 3; ++j) {
            const double* p = &vertices_[3 * faces_[3 * f + j]];
            for (int r = 0; r < 3; ++r)
                for (int c = 0; c < 3; ++c) cov[r][c] += (p[r] - mean[r]) * (p[c] - mean[c]);
        }
    }
    double axes[3][3];
    symmetric_axes(cov, axes);
    double lo[3] = {kInf, kInf, kInf}, hi[3] = {-kInf, -kInf, -kInf};
    for (std::int32_t i = first; i < last; ++i) {
        const std::size_t f = static_cast<std::size_t>(order_[static_cast<std::size_t>(i)]);
        for (int j = 0; j < 3; ++j) {
            const double* p = &vertices_[3 * faces_[3 * f + j]];
            for (int r = 0; r < 3; ++r) {
                const double x = axes[r][0] * p[0] + axes[r][1] * p[1] + axes[r][2] * p[2];
                lo[r] = std::min(lo[r], x), hi[r] = std::max(hi[r], x);
            }
        }
    }
    for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) n.rot[3 * r + k] = axes[r][k];
        // rounded outward so that rounding in the frame change never lets a corner out
        const double pad = 1e-9 * (std::fabs(lo[r]) + std::fabs(hi[r]) + 1.0);
        n.e[r] = 0.5 * (hi[r] - lo[r]) + pad;
        const double mid = 0.5 * (lo[r] + hi[r]);
        for (int k = 0; k < 3; ++k) n.c[k] = (r == 0 ? 0.0 : n.c[k]) + mid * axes[r][k];
    }
}

void Mesh::build_normals() {
    const std::size_t nf = face_count(), nv = vertex_count();
    face_normal_.assign(3 * nf, 0.0);
    edge_normal_.assign(9 * nf, 0.0);
    vertex_normal_.assign(3 * nv, 0.0);
    for (std::size_t f = 0; f < nf; ++f) {
        const double* P[3] = {&vertices_[3 * faces_[3 * f]], &vertices_[3 * faces_[3 * f + 1]],
                              &vertices_[3 * faces_[3 * f + 2]]};
        double e1[3], e2[3], n[3];
        sub(P[1], P[0], e1), sub(P[2], P[0], e2), cross(e1, e2, n);
        const double len = std::sqrt(dot(n, n));
        if (len > 0.0)
            for (int k = 0; k < 3; ++k) face_normal_[3 * f + k] = n[k] / len;
        for (int j = 0; j < 3; ++j) {  // the angle at corner j weighs the face normal at that vertex
            double u[3], w[3];
            sub(P[(j + 1) % 3], P[j], u), sub(P[(j + 2) % 3], P[j], w);
            double c[3];
            cross(u, w, c);
            const double angle = std::atan2(std::sqrt(dot(c, c)), dot(u, w));
            for (int k = 0; k < 3; ++k)
                vertex_normal_[3 * static_cast<std::size_t>(faces_[3 * f + j]) + k] += angle * face_normal_[3 * f + k];
        }
    }
    // every undirected edge once in each direction: (low, high, face, edge, forward)
    struct Edge {
        std::int64_t lo, hi;
        std::size_t face;
        int edge;
        bool forward;
    };
    std::vector<Edge> edges;
    edges.reserve(3 * nf);
    for (std::size_t f = 0; f < nf; ++f)
        for (int e = 0; e < 3; ++e) {
            const std::int64_t u = faces_[3 * f + e], v = faces_[3 * f + (e + 1) % 3];
            edges.push_back(Edge{std::min(u, v), std::max(u, v), f, e, u < v});
        }
    std::sort(edges.begin(), edges.end(),
              [](const Edge& x, const Edge& y) { return std::tie(x.lo, x.hi) < std::tie(y.lo, y.hi); });
    for (std::size_t i = 0; i < edges.size();) {
        std::size_t j = i;
        while (j < edges.size() && edges[j].lo == edges[i].lo && edges[j].hi == edges[i].hi) ++j;
        const std::string name = "edge (" + std::to_string(edges[i].lo) + ", " + std::to_string(edges[i].hi) + ")";
        if (j - i != 2)
            throw std::invalid_argument(name + " is shared by " + std::to_string(j - i) +
                                        " faces, not 2: the surface is not closed and manifold");
        const Edge& x = edges[i];
        const Edge& y = edges[i + 1];
        if (x.forward == y.forward)
            throw std::invalid_argument(name + ": " + face_text(x.face) + " and " + face_text(y.face) +
                                        " are not consistently oriented");
        for (int k = 0; k < 3; ++k) {
            const double s = face_normal_[3 * x.face + k] + face_normal_[3 * y.face + k];
            edge_normal_[9 * x.face + 3 * static_cast<std::size_t>(x.edge) + k] = s;
            edge_normal_[9 * y.face + 3 * static_cast<std::size_t>(y.edge) + k] = s;
        }
        i = j;
    }
}

Mesh::Hit Mesh::nearest(const double* p, std::int32_t hint) const noexcept {
    Hit best{kInf, {0, 0, 0}, -1, 0};
    if (hint >= 0) {  // warm start: the distance to a nearby face bounds the search from the first node
        const std::size_t f = static_cast<std::size_t>(hint);
        best.face = hint;
        best.dist_sq = closest_on_triangle(p, &vertices_[3 * faces_[3 * f]], &vertices_[3 * faces_[3 * f + 1]],
                                           &vertices_[3 * faces_[3 * f + 2]], best.point, best.feature);
    }
    std::array<std::int32_t, kStack> stack;
    int top = 0;
    stack[static_cast<std::size_t>(top++)] = 0;
    while (top > 0) {
        const Node& n = nodes_[static_cast<std::size_t>(stack[static_cast<std::size_t>(--top)])];
        if (node_point_sq(n, p) >= best.dist_sq) continue;
        if (n.count > 0) {
            for (std::int32_t i = n.first; i < n.first + n.count; ++i) {
                const std::size_t f = static_cast<std::size_t>(order_[static_cast<std::size_t>(i)]);
                double c[3];
                int feature = 0;
                const double d = closest_on_triangle(p, &vertices_[3 * faces_[3 * f]], &vertices_[3 * faces_[3 * f + 1]],
                                                     &vertices_[3 * faces_[3 * f + 2]], c, feature);
                if (d < best.dist_sq) best = Hit{d, {c[0], c[1], c[2]}, static_cast<std::int32_t>(f), feature};
            }
            continue;
        }
        const auto l = n.first, r = n.first + 1;
        const double dl = node_point_sq(nodes_[static_cast<std::size_t>(l)], p);
        const double dr = node_point_sq(nodes_[static_cast<std::size_t>(r)], p);
        const bool left_first = dl <= dr;  // the nearer child is popped first
        if (top + 2 > kStack) continue;  // unreachable for a median-split tree; never overflow
        if ((left_first ? dr : dl) < best.dist_sq) stack[static_cast<std::size_t>(top++)] = left_first ? r : l;
        if ((left_first ? dl : dr) < best.dist_sq) stack[static_cast<std::size_t>(top++)] = left_first ? l : r;
    }
    return best;
}

double Mesh::closest_point(const double* p, double* point) const noexcept {
    const Hit h = nearest(p, -1);
    if (point) std::copy(h.point, h.point + 3, point);
    return std::sqrt(h.dist_sq);
}

double Mesh::sign_at(const double* p, const Hit& h) const noexcept {
    if (interior_ == MeshInterior::Surface || h.face < 0) return 1.0;
    const std::size_t f = static_cast<std::size_t>(h.face);
    const double* n = h.feature == 0   ? &face_normal_[3 * f]
                      : h.feature <= 3 ? &vertex_normal_[3 * static_cast<std::size_t>(
                                                              faces_[3 * f + static_cast<std::size_t>(h.feature - 1)])]
                                       : &edge_normal_[9 * f + 3 * static_cast<std::size_t>(h.feature - 4)];
    double d[3];
    sub(p, h.point, d);
    const bool outside = dot(d, n) >= 0.0;
    return (outside == (interior_ == MeshInterior::Solid)) ? 1.0 : -1.0;
}

double Mesh::signed_distance(const double* p) const noexcept {
    const Hit h = nearest(p, -1);
    return sign_at(p, h) * std::sqrt(h.dist_sq);
}

double Mesh::signed_distance_from(const double* p, std::int32_t& hint) const noexcept {
    const Hit h = nearest(p, hint >= 0 && static_cast<std::size_t>(hint) < face_count() ? hint : -1);
    hint = h.face;
    return sign_at(p, h) * std::sqrt(h.dist_sq);
}

void Mesh::bounds(double* lo, double* hi) const noexcept {
    for (int k = 0; k < 3; ++k) lo[k] = nodes_[0].lo[k], hi[k] = nodes_[0].hi[k];
}

double Mesh::segment_distance(const double* a, const double* b, double tolerance_mm) const noexcept {
    return segment_nearest(a, b, tolerance_mm, 0.0, 0.0).dist;
}

Mesh::SegmentHit Mesh::segment_nearest(const double* a, const double* b, double tolerance_mm, double stop_at,
                                       double relative) const noexcept {
    const Segment seg(a, b);
    const double tol0 = std::max(0.0, tolerance_mm), rel = std::max(0.0, relative);
    const double stop = std::max(0.0, stop_at);
    SegmentHit best{kInf, kInf, 0.0, -1};
    double floor = kInf;  // the smallest bound of a subtree skipped only by the tolerance
    // (node, its bound) pairs: a child's bound is computed once, when its parent is opened
    std::array<std::pair<std::int32_t, double>, kStack> stack;
    int top = 0;
    stack[static_cast<std::size_t>(top++)] = {0, box_segment_bound(nodes_[0], seg, kInf)};
    while (top > 0 && best.dist > stop) {
        const double tol = best.dist < kInf ? tol0 + rel * best.dist : tol0;
        const auto [id, bound] = stack[static_cast<std::size_t>(--top)];
        if (bound >= best.dist) continue;
        if (bound >= best.dist - tol) {
            floor = std::min(floor, bound);
            continue;
        }
        const Node& n = nodes_[static_cast<std::size_t>(id)];
        if (n.count > 0) {
            for (std::int32_t i = n.first; i < n.first + n.count; ++i) {
                const std::size_t f = static_cast<std::size_t>(order_[static_cast<std::size_t>(i)]);
                const double* ball = &face_ball_[4 * f];
                double tmp[3];
                const double lb = std::sqrt(point_segment_sq(ball, a, b, tmp)) - ball[3];
                if (lb >= best.dist - tol) {
                    if (lb < best.dist) floor = std::min(floor, lb);
                    continue;
                }
                double t = 0.0;
                const double d = std::sqrt(segment_triangle_sq(a, b, &vertices_[3 * faces_[3 * f]],
                                                               &vertices_[3 * faces_[3 * f + 1]],
                                                               &vertices_[3 * faces_[3 * f + 2]], t));
                if (d < best.dist) best = SegmentHit{d, d, t, static_cast<std::int32_t>(f)};
            }
            continue;
        }
        if (top + 2 > kStack) continue;
        const auto l = n.first, r = n.first + 1;
        const double bl = box_segment_bound(nodes_[static_cast<std::size_t>(l)], seg, best.dist - tol);
        const double br = box_segment_bound(nodes_[static_cast<std::size_t>(r)], seg, best.dist - tol);
        const bool left_first = bl <= br;  // the nearer child is popped first
        stack[static_cast<std::size_t>(top++)] = left_first ? std::make_pair(r, br) : std::make_pair(l, bl);
        stack[static_cast<std::size_t>(top++)] = left_first ? std::make_pair(l, bl) : std::make_pair(r, br);
    }
    best.dist = std::min(best.dist, floor);
    return best;
}

// The largest h(t) = -sd(a + t (b - a)) over t in [0, 1] (the deepest penetration of the segment), by
// branch and bound: h is L-Lipschitz in t with L = |b - a|, so on [t0, t1] it stays below
// (h0 + h1 + L (t1 - t0)) / 2.  Returns an upper bound within tol of the maximum (or the bound reached
// after kMeshDepthEvaluations evaluations).
double Mesh::max_depth(const double* a, const double* b, double tol) const noexcept {
    const double L = std::sqrt(dist_sq(a, b));
    std::int32_t last = -1;  // the previous evaluation's face warm-starts the next (they are close)
    auto h_at = [&](double t) {
        const double x[3] = {a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])};
        const Hit h = nearest(x, last);
        last = h.face;
        return -sign_at(x, h) * std::sqrt(h.dist_sq);
    };
    const double h0 = h_at(0.0);
    if (!(L > 0.0)) return h0;
    const double h1 = h_at(1.0);
    double best = std::max(h0, h1), dropped = -kInf;
    std::array<Interval, 1024> heap;
    std::size_t size = 0;
    heap[size++] = Interval{0.0, 1.0, h0, h1, 0.5 * (h0 + h1 + L)};
    int evals = 2;
    while (size > 0) {
        std::pop_heap(heap.begin(), heap.begin() + static_cast<std::ptrdiff_t>(size));
        const Interval top = heap[--size];
        if (top.ub - best <= tol || evals >= kMeshDepthEvaluations || size + 2 > heap.size())
            return std::max(top.ub, dropped);
        const double tm = 0.5 * (top.t0 + top.t1), hm = h_at(tm);
        ++evals;
        best = std::max(best, hm);
        const Interval kids[2] = {{top.t0, tm, top.h0, hm, 0.5 * (top.h0 + hm + L * (tm - top.t0))},
                                  {tm, top.t1, hm, top.h1, 0.5 * (hm + top.h1 + L * (top.t1 - tm))}};
        for (const Interval& k : kids) {
            if (k.ub <= best + tol) {
                dropped = std::max(dropped, k.ub);  // cannot raise the answer by more than tol
                continue;
            }
            heap[size++] = k;
            std::push_heap(heap.begin(), heap.begin() + static_cast<std::ptrdiff_t>(size));
        }
    }
    return std::max(best, dropped);
}

double Mesh::capsule_clearance(const double* a, const double* b, double radius, double tolerance_mm,
                               double cutoff, double relative, bool known_free) const noexcept {
    const double tol = std::max(0.0, tolerance_mm);
    const bool fast = tol > 0.0 || relative > 0.0;  // the search may have skipped the true nearest face
    const SegmentHit s = segment_nearest(a, b, tol, cutoff + radius, relative);
    // the clearance never exceeds (distance to the surface) - radius, on either side of it
    if (s.found - radius <= cutoff) return -kInf;
    if (interior_ == MeshInterior::Surface || known_free) return s.dist - radius;
    if (s.dist > kMeshTouchMm) {  // apart from the surface: the whole segment is on one side
        // the side of the segment's closest point x, whose closest surface point lies on the face found
        // (exactly so without a tolerance; with one, the exact search from that face decides)
        const double x[3] = {a[0] + s.t * (b[0] - a[0]), a[1] + s.t * (b[1] - a[1]), a[2] + s.t * (b[2] - a[2])};
        Hit h{0, {0, 0, 0}, s.face, 0};
        if (fast) {
            h = nearest(x, s.face);
        } else {
            const std::size_t f = static_cast<std::size_t>(s.face);
            h.dist_sq = closest_on_triangle(x, &vertices_[3 * faces_[3 * f]], &vertices_[3 * faces_[3 * f + 1]],
                                            &vertices_[3 * faces_[3 * f + 2]], h.point, h.feature);
        }
        if (sign_at(x, h) > 0.0) return s.dist - radius;
    }
    // in the obstacle, or crossing its surface: the deepest point of the axis
    return -max_depth(a, b, tol > 0.0 ? tol : kMeshDepthTolMm) - radius;
}

double mesh_min_clearance(const MeshSet& set, const double* pts_in, std::size_t k, double radius,
                          double cutoff) noexcept {
    double moved[3 * kMeshSetMaxPoints];
    const double* pts = pts_in;
    if (set.moved) {  // into the meshes' frame
        const double* R = set.rotation;
        k = std::min(k, kMeshSetMaxPoints);
        for (std::size_t i = 0; i < k; ++i) {
            const double* p = pts_in + 3 * i;
            for (int r = 0; r < 3; ++r)
                moved[3 * i + r] = R[3 * r] * p[0] + R[3 * r + 1] * p[1] + R[3 * r + 2] * p[2] + set.translation[r];
        }
        pts = moved;
    }
    if (set.fields != nullptr) {  // the field near the surface, the tree (with a relative slack) beyond it
        double best = kInf;
        for (std::size_t j = 0; j < set.count; ++j) {
            const MeshField& field = *set.fields[j];
            const double trusted = field.band_mm() - field.error_mm() - radius;  // the field is tight below this
            for (std::size_t i = 0; i + 1 < k; ++i) {
                const double* a = pts + 3 * i;
                const double* b = pts + 3 * (i + 1);
                double v = field.capsule_lower_bound(a, b, radius, best);
                // beyond the band or the grid the field's bound may be loose: the tree with a relative slack
                // (a positive bound already says the link is in free space: no side test)
                if (v < best && (v > trusted || !field.covers(a, b))) {
                    const double t = set.meshes[j]->capsule_clearance(a, b, radius, set.tolerance_mm, cutoff,
                                                                      kFarRelative, v > 0.0);
                    if (t == -kInf) return -kInf;  // the tree found the link within the cutoff: it loses
                    v = std::max(v, t);
                }
                best = std::min(best, v);
                if (best <= cutoff) return -kInf;
            }
        }
        return best;
    }
    double best = kInf;
    for (std::size_t j = 0; j < set.count; ++j)
        for (std::size_t i = 0; i + 1 < k; ++i) {
            const double v = set.meshes[j]->capsule_clearance(pts + 3 * i, pts + 3 * (i + 1), radius,
                                                              set.tolerance_mm, cutoff);
            if (v <= cutoff) return -kInf;
            best = std::min(best, v);
        }
    return best;
}

void signed_distance_batch(const Mesh& mesh, std::size_t count, const double* points, double* out,
                           std::size_t threads) {
    parallel_for(count, threads, [&](std::size_t i) { out[i] = mesh.signed_distance(points + 3 * i); });
}

void polyline_clearance_batch(const Mesh& mesh, std::size_t count, std::size_t k, const double* chains,
                              double radius, double tolerance_mm, double* out, std::size_t threads, double relative) {
    if (k < 2) return;
    parallel_for(count, threads, [&](std::size_t i) {
        const double* pts = chains + 3 * k * i;
        for (std::size_t j = 0; j + 1 < k; ++j)
            out[(k - 1) * i + j] = mesh.capsule_clearance(pts + 3 * j, pts + 3 * (j + 1), radius, tolerance_mm,
                                                          -kInf, relative);
    });
}

}  // namespace snakeik
