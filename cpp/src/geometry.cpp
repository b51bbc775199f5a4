// Distance geometry (snakeik/geometry.hpp).
#include "snakeik/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "search_common.hpp"
#include "snakeik/batch.hpp"

namespace snakeik {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kBig = 3.273390607896142e150;  // 2^500 (geometry._BIG)
constexpr double kLengthEpsMm = 1e-12;           // LENGTH_EPS_MM
constexpr std::size_t kGroup = 16;               // segments per pruning group

double max_abs(const double* v, std::size_t size) noexcept {
    double big = 0.0;
    for (std::size_t i = 0; i < size; ++i) big = std::max(big, std::fabs(v[i]));
    return big;
}

// v(l, j) = |closest point of link l - centre j| - radius j - link radius for every link and sphere, on the
// coordinates divided by `scale` and multiplied back (scale 1: the plain arithmetic).
template <class Emit>
inline void link_sphere_clearances(const double* pts, std::size_t links, std::size_t m, const double* centers,
                                   const double* radii, double rho, double scale, const Emit& emit) noexcept {
    if (scale == 1.0) {
        for (std::size_t l = 0; l < links; ++l)
            for (std::size_t j = 0; j < m; ++j)
                emit(l, j, exact::detail::segment_point_distance(pts + 3 * l, pts + 3 * (l + 1), centers + 3 * j,
                                                                 kLengthEpsMm) -
                               radii[j] - rho);
        return;
    }
    for (std::size_t l = 0; l < links; ++l) {
        double a[3], b[3];
        for (int r = 0; r < 3; ++r) {
            a[r] = pts[3 * l + r] / scale;
            b[r] = pts[3 * (l + 1) + r] / scale;
        }
        for (std::size_t j = 0; j < m; ++j) {
            const double c[3] = {centers[3 * j] / scale, centers[3 * j + 1] / scale, centers[3 * j + 2] / scale};
            const double d = exact::detail::segment_point_distance(a, b, c, kLengthEpsMm / scale);
            emit(l, j, (d - radii[j] / scale - rho / scale) * scale);
        }
    }
}

// timing._segments_distance: w = clip((p - a).ab / max(|ab|^2, 1e-300), 0, 1), |p - (a + w ab)|.
inline double segment_distance(const double* p, const double* a, const double* b) noexcept {
    const double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double L2 = std::max(ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2], 1e-300);
    const double w =
        std::min(std::max(((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1] + (p[2] - a[2]) * ab[2]) / L2, 0.0), 1.0);
    const double d[3] = {p[0] - (a[0] + w * ab[0]), p[1] - (a[1] + w * ab[1]), p[2] - (a[2] + w * ab[2])};
    return std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

}  // namespace

double distance_scale(double big) noexcept {
    if (!(big > kBig)) return 1.0;  // (also NaN: the callers' finite checks name it)
    return std::ldexp(1.0, std::min(static_cast<int>(std::ceil(std::log2(big))), 1023));
}

double capsule_sphere_min_clearance(const double* pts, std::size_t links, std::size_t m, const double* centers,
                                    const double* radii, double link_radius, double scale) noexcept {
    double best = kInf;
    link_sphere_clearances(pts, links, m, centers, radii, link_radius, scale,
                           [&](std::size_t, std::size_t, double v) { best = std::min(best, v); });
    return best;
}

void capsule_sphere_clearance_batch(std::size_t count, std::size_t k, const double* pts, std::size_t m,
                                    const double* centers, const double* radii, double link_radius, double* out,
                                    std::size_t threads) {
    if (k < 2 || m == 0) return;
    const double big = std::max(std::max(max_abs(pts, count * k * 3), max_abs(centers, 3 * m)),
                                std::max(max_abs(radii, m), std::fabs(link_radius)));
    const double scale = distance_scale(big);  // one scale for the whole batch, as Python's one array
    parallel_for(count, threads, [&](std::size_t i) {
        double* o = out + (k - 1) * m * i;
        link_sphere_clearances(pts + 3 * k * i, k - 1, m, centers, radii, link_radius, scale,
                               [&](std::size_t l, std::size_t j, double v) { o[l * m + j] = v; });
    });
}

void point_polyline_distance(std::size_t N, const double* points, std::size_t M, const double* curve, double* out) {
    if (M == 1) {
        for (std::size_t i = 0; i < N; ++i) {
            const double* p = points + 3 * i;
            const double d[3] = {p[0] - curve[0], p[1] - curve[1], p[2] - curve[2]};
            out[i] = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        }
        return;
    }
    const std::size_t S = M - 1, G = (S + kGroup - 1) / kGroup;
    // each group's ball: the middle of its vertices' box, and the farthest vertex
    std::vector<double> ball(4 * G);
    for (std::size_t g = 0; g < G; ++g) {
        const std::size_t v0 = g * kGroup, v1 = std::min(v0 + kGroup, S);
        double lo[3] = {kInf, kInf, kInf}, hi[3] = {-kInf, -kInf, -kInf};
        for (std::size_t v = v0; v <= v1; ++v)
            for (int r = 0; r < 3; ++r) {
                lo[r] = std::min(lo[r], curve[3 * v + r]);
                hi[r] = std::max(hi[r], curve[3 * v + r]);
            }
        double* c = &ball[4 * g];
        for (int r = 0; r < 3; ++r) c[r] = 0.5 * (lo[r] + hi[r]);
        double r2 = 0.0;
        for (std::size_t v = v0; v <= v1; ++v) {
            const double d[3] = {curve[3 * v] - c[0], curve[3 * v + 1] - c[1], curve[3 * v + 2] - c[2]};
            r2 = std::max(r2, d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        }
        c[3] = std::sqrt(r2);
    }
    std::vector<double> dc(G);
    for (std::size_t i = 0; i < N; ++i) {
        const double* p = points + 3 * i;
        double ub = kInf;
        for (std::size_t g = 0; g < G; ++g) {
            const double* c = &ball[4 * g];
            const double d[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
            dc[g] = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            ub = std::min(ub, dc[g] + c[3]);  // a vertex lies in the ball: the polyline is at most this far
        }
        const double cut = ub + 1e-9 * (1.0 + ub);  // rounding slack: no group that may hold the minimum is left out
        double best = kInf;
        for (std::size_t g = 0; g < G; ++g) {
            if (dc[g] - ball[4 * g + 3] > cut) continue;
            const std::size_t s1 = std::min((g + 1) * kGroup, S);
            for (std::size_t s = g * kGroup; s < s1; ++s)
                best = std::min(best, segment_distance(p, curve + 3 * s, curve + 3 * (s + 1)));
        }
        out[i] = best;
    }
}

}  // namespace snakeik
