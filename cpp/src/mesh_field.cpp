// The conservative signed-distance field of a mesh (see snakeik/mesh_field.hpp).
#include "snakeik/mesh_field.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include "snakeik/batch.hpp"

namespace snakeik {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::size_t kCoarse = 4;                 // fine nodes per coarse cell edge
constexpr std::size_t kMaxNodes = 64u << 20;       // 64 Mi nodes (256 MiB of floats)
constexpr int kMaxIntervals = 256;

// v rounded down to a float (a lower bound stays one).
float floor_float(double v) noexcept {
    float f = static_cast<float>(v);
    if (static_cast<double>(f) > v) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
    return f;
}

inline double norm3(double x, double y, double z) noexcept { return std::sqrt(x * x + y * y + z * z); }

}  // namespace

MeshField::MeshField(const Mesh& mesh, double spacing_mm, double margin_mm, double band_mm)
    : s_(spacing_mm), band_(band_mm) {
    if (!(spacing_mm > 0.0) || !std::isfinite(spacing_mm)) throw std::invalid_argument("spacing_mm must be > 0");
    if (!(band_mm > 0.0)) throw std::invalid_argument("band_mm must be > 0");
    if (!(margin_mm >= 0.0) || !std::isfinite(margin_mm)) throw std::invalid_argument("margin_mm must be >= 0");
    double mlo[3], mhi[3];
    mesh.bounds(mlo, mhi);
    for (int k = 0; k < 3; ++k) mesh_lo_[k] = mlo[k], mesh_hi_[k] = mhi[k];
    obstacle_outside_ = mesh.interior() == MeshInterior::Free;
    std::size_t total = 1;
    for (int k = 0; k < 3; ++k) {
        lo_[k] = mlo[k] - margin_mm;
        const double cells = std::ceil((mhi[k] + margin_mm - lo_[k]) / s_);
        if (!(cells < 1e7)) throw std::invalid_argument("the field's grid is too large; use a larger spacing_mm");
        n_[k] = std::max<std::size_t>(2, static_cast<std::size_t>(cells) + 1);
        total *= n_[k];
        if (total > kMaxNodes)
            throw std::invalid_argument("the field's grid would have more than " + std::to_string(kMaxNodes) +
                                        " nodes; use a larger spacing_mm or a smaller margin_mm");
    }
    // the coarse grid: exact values every kCoarse nodes (and one past the end)
    std::size_t nc[3];
    for (int k = 0; k < 3; ++k) nc[k] = (n_[k] - 1 + kCoarse - 1) / kCoarse + 1;
    std::vector<double> coarse(nc[0] * nc[1] * nc[2]);
    std::int32_t hint = -1;
    for (std::size_t i = 0; i < nc[0]; ++i)
        for (std::size_t j = 0; j < nc[1]; ++j)
            for (std::size_t k = 0; k < nc[2]; ++k) {
                const double p[3] = {lo_[0] + static_cast<double>(i * kCoarse) * s_,
                                     lo_[1] + static_cast<double>(j * kCoarse) * s_,
                                     lo_[2] + static_cast<double>(k * kCoarse) * s_};
                coarse[(i * nc[1] + j) * nc[2] + k] = mesh.signed_distance_from(p, hint);
            }
    values_.resize(total);
    const double S = static_cast<double>(kCoarse) * s_;
    for (std::size_t i = 0; i < n_[0]; ++i) {
        const std::size_t ci = std::min(i / kCoarse, nc[0] - 2);
        for (std::size_t j = 0; j < n_[1]; ++j) {
            const std::size_t cj = std::min(j / kCoarse, nc[1] - 2);
            for (std::size_t k = 0; k < n_[2]; ++k) {
                const std::size_t ck = std::min(k / kCoarse, nc[2] - 2);
                const double p[3] = {lo_[0] + static_cast<double>(i) * s_, lo_[1] + static_cast<double>(j) * s_,
                                     lo_[2] + static_cast<double>(k) * s_};
                // the coarse cell's corners bound sd(p) from both sides (1-Lipschitz)
                double lower = -kInf, upper = kInf;
                for (std::size_t c = 0; c < 8; ++c) {
                    const std::size_t gi = ci + (c >> 2), gj = cj + ((c >> 1) & 1), gk = ck + (c & 1);
                    const double d = norm3(p[0] - (lo_[0] + static_cast<double>(gi) * S),
                                           p[1] - (lo_[1] + static_cast<double>(gj) * S),
                                           p[2] - (lo_[2] + static_cast<double>(gk) * S));
                    const double v = coarse[(gi * nc[1] + gj) * nc[2] + gk];
                    lower = std::max(lower, v - d);
                    upper = std::min(upper, v + d);
                }
                double value = lower;
                if (!(lower > band_ || upper < -band_)) {  // may lie within the band: exact
                    value = mesh.signed_distance_from(p, hint);
                    ++exact_nodes_;
                }
                values_[(i * n_[1] + j) * n_[2] + k] = floor_float(value);
            }
        }
    }
}

double MeshField::error_mm() const noexcept { return std::sqrt(3.0) * s_ / 2.0 + s_ / 2.0; }

bool MeshField::covers(const double* a, const double* b) const noexcept {
    for (int k = 0; k < 3; ++k) {
        const double hi = lo_[k] + static_cast<double>(n_[k] - 1) * s_;
        if (std::min(a[k], b[k]) < lo_[k] || std::max(a[k], b[k]) > hi) return false;
    }
    return true;
}

double MeshField::lower_bound(const double* p) const noexcept {
    double q[3], out = 0.0;
    std::size_t c[3];
    for (int k = 0; k < 3; ++k) {
        const double hi = lo_[k] + static_cast<double>(n_[k] - 1) * s_;
        q[k] = std::min(std::max(p[k], lo_[k]), hi);
        out += (p[k] - q[k]) * (p[k] - q[k]);
        const double f = std::floor((q[k] - lo_[k]) / s_);
        c[k] = std::min(static_cast<std::size_t>(f > 0.0 ? f : 0.0), n_[k] - 2);
    }
    double best = -kInf;
    for (std::size_t m = 0; m < 8; ++m) {
        const std::size_t i = c[0] + (m >> 2), j = c[1] + ((m >> 1) & 1), k = c[2] + (m & 1);
        const double d = norm3(q[0] - (lo_[0] + static_cast<double>(i) * s_), q[1] - (lo_[1] + static_cast<double>(j) * s_),
                               q[2] - (lo_[2] + static_cast<double>(k) * s_));
        best = std::max(best, at_node(i, j, k) - d);
    }
    const double bound = best - std::sqrt(out);  // outside the grid: the bound at its nearest point, less the way
    if (obstacle_outside_ || out == 0.0) return bound;
    double box = 0.0;  // the surface lies in the mesh's box, and the solid inside it
    for (int k = 0; k < 3; ++k) {
        const double g = std::max({mesh_lo_[k] - p[k], 0.0, p[k] - mesh_hi_[k]});
        box += g * g;
    }
    return std::max(bound, std::sqrt(box));
}

double MeshField::box_bound(const double* a, const double* b) const noexcept {
    if (obstacle_outside_) return -kInf;  // a Free mesh's obstacle is everywhere outside its box
    double gap = 0.0, mid = 0.0, half = 0.0;
    for (int k = 0; k < 3; ++k) {
        const double lo = std::min(a[k], b[k]), hi = std::max(a[k], b[k]);
        const double g = std::max({mesh_lo_[k] - hi, 0.0, lo - mesh_hi_[k]});
        gap += g * g;
        const double m = 0.5 * (a[k] + b[k]);
        const double h = std::max({mesh_lo_[k] - m, 0.0, m - mesh_hi_[k]});
        mid += h * h;
        half += (b[k] - a[k]) * (b[k] - a[k]);
    }
    const double d = std::max(std::sqrt(gap), std::sqrt(mid) - 0.5 * std::sqrt(half));
    // outside the box sd is at least the distance to it; a segment that may reach into the box has no
    // such bound (it may be inside the solid)
    return d > 0.0 ? d : -kInf;
}

double MeshField::capsule_lower_bound(const double* a, const double* b, double radius, double ceiling) const noexcept {
    // the solid (or surface) lies in the mesh's box: a link far from the box cannot lower a minimum
    const double far = box_bound(a, b) - radius;
    if (far >= ceiling) return far;
    const double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double L = norm3(ab[0], ab[1], ab[2]);
    auto bound_at = [&](double t) {
        const double x[3] = {a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]};
        return lower_bound(x);
    };
    if (!(L > 0.0)) return bound_at(0.0) - radius;
    struct Iv {
        double t0, t1, b0, b1;
    };
    std::array<Iv, kMaxIntervals> stack;
    int top = 0;
    const double b0 = bound_at(0.0), b1 = bound_at(1.0);
    double least = std::min(b0, b1);  // the least sample bound so far
    stack[static_cast<std::size_t>(top++)] = Iv{0.0, 1.0, b0, b1};
    const double slack = 0.5 * s_;
    const double enough = ceiling + radius;  // an interval bounded above this cannot lower a caller's minimum
    double result = least;
    while (top > 0) {
        const Iv iv = stack[static_cast<std::size_t>(--top)];
        const double cone = 0.5 * (iv.b0 + iv.b1 - L * (iv.t1 - iv.t0));  // no sd on [t0, t1] is below it
        if (cone >= least - slack || cone >= enough || top + 2 > kMaxIntervals) {
            result = std::min(result, cone);
            continue;
        }
        const double tm = 0.5 * (iv.t0 + iv.t1), vm = bound_at(tm);
        least = std::min(least, vm);
        stack[static_cast<std::size_t>(top++)] = Iv{iv.t0, tm, iv.b0, vm};
        stack[static_cast<std::size_t>(top++)] = Iv{tm, iv.t1, vm, iv.b1};
    }
    return std::min(result, least) - radius;
}

double field_min_clearance(const MeshField* const* fields, std::size_t count, const double* pts, std::size_t k,
                           double radius) noexcept {
    double best = kInf;
    for (std::size_t j = 0; j < count; ++j)
        for (std::size_t i = 0; i + 1 < k; ++i)
            best = std::min(best, fields[j]->capsule_lower_bound(pts + 3 * i, pts + 3 * (i + 1), radius, best));
    return best;
}

void field_clearance_batch(const MeshField& field, std::size_t count, std::size_t k, const double* chains,
                           double radius, double* out, std::size_t threads) {
    if (k < 2) return;
    parallel_for(count, threads, [&](std::size_t i) {
        const double* pts = chains + 3 * k * i;
        for (std::size_t j = 0; j + 1 < k; ++j)
            out[(k - 1) * i + j] = field.capsule_lower_bound(pts + 3 * j, pts + 3 * (j + 1), radius, kInf);
    });
}

}  // namespace snakeik
