// Configurations and certified edges among obstacles (snakeik/cspace.hpp): Python's ConfigChecker.clearance
// and edges_valid, written once for one configuration / one edge.
#include "snakeik/cspace.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "snakeik/batch.hpp"
#include "snakeik/geometry.hpp"
#include "snakeik/kinematics.hpp"

namespace snakeik {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kLevels = 30;        // ConfigChecker.edges_valid: 30 passes of splitting
// The most clearance evaluations one edge may take: an edge grazing an obstacle at the required clearance
// along a stretch would otherwise split without end (4 intervals per level); past this it is invalid (the safe
// verdict).
constexpr long kMaxEdgeSamples = 200000;
constexpr std::size_t kMinEdgesPerThread = 64;

void grow(const ConfigSpace& cs, EdgeWork& w) {
    const std::size_t n = cs.chain.n();
    if (w.pts.size() < 3 * (n + 1)) w.pts.resize(3 * (n + 1));
    if (w.q.size() < n) w.q.resize(n);
}

bool inside(const ConfigSpace& cs, const double* q) noexcept {
    for (std::size_t i = 0; i < cs.chain.n(); ++i)
        if (!(q[i] >= cs.lo[i] && q[i] <= cs.hi[i])) return false;
    return true;
}

// The clearance of configuration a + s (b - a).
double clearance_at(const ConfigSpace& cs, const double* a, const double* b, double s, EdgeWork& w) noexcept {
    const std::size_t n = cs.chain.n();
    for (std::size_t i = 0; i < n; ++i) w.q[i] = a[i] + s * (b[i] - a[i]);
    return config_clearance(cs, w.q.data(), w);
}

struct Edge {
    const ConfigSpace& cs;
    const double* a;
    const double* b;
    double motion;  // mm of point motion over the whole edge
    EdgeWork& w;
    long* budget;   // clearance evaluations left

    // Interval [s0, s1] with end clearances c0, c1 at splitting level `level`: certified (true) or not.
    bool certify(double s0, double s1, double c0, double c1, int level) const noexcept {
        const double req = cs.required_mm;
        if (!(c0 + c1 - (s1 - s0) * motion < 2.0 * req)) return true;
        double s[5] = {s0, 0.0, 0.0, 0.0, s1};
        double c[5] = {c0, 0.0, 0.0, 0.0, c1};
        *budget -= 3;
        if (*budget < 0) return false;  // too many samples: not certified (safe)
        for (int k = 1; k <= 3; ++k) {
            s[k] = s0 + (0.25 * k) * (s1 - s0);
            c[k] = clearance_at(cs, a, b, s[k], w);
            if (c[k] < req) return false;
        }
        if (level + 1 >= kLevels) return false;  // not certified after the last pass: touching
        for (int k = 0; k < 4; ++k)
            if (!certify(s[k], s[k + 1], c[k], c[k + 1], level + 1)) return false;
        return true;
    }
};

}  // namespace

double config_clearance(const ConfigSpace& cs, const double* q, EdgeWork& w) noexcept {
    const std::size_t n = cs.chain.n(), m = cs.radii.size();
    if (m == 0 && cs.fields.empty()) return kInf;
    grow(cs, w);
    double* pts = w.pts.data();
    fk_points(cs.chain, q, pts);
    // the spheres' radii include the links' capsule radius (ConfigChecker.radii)
    double best = capsule_sphere_min_clearance(pts, n, m, cs.centers.data(), cs.radii.data(), 0.0);
    // each link's bound refined in full (no ceiling): the values MeshObstacle.capsule_lower_bound reports
    for (const MeshField* f : cs.fields)
        for (std::size_t i = 0; i < n; ++i)
            best = std::min(best, f->capsule_lower_bound(pts + 3 * i, pts + 3 * (i + 1), cs.link_radius));
    return best;
}

bool edge_valid(const ConfigSpace& cs, const double* a, const double* b, int initial, EdgeWork& w) noexcept {
    if (!(inside(cs, a) && inside(cs, b))) return false;  // limits are boxes: the segment stays inside
    if (cs.radii.empty() && cs.fields.empty()) return true;
    grow(cs, w);
    const std::size_t n = cs.chain.n();
    double motion = 0.0;
    for (std::size_t i = 0; i < n; ++i) motion += std::fabs(b[i] - a[i]) * cs.reach[i];
    const double req = cs.required_mm;
    const double first = std::ceil(motion / std::max(req, cs.sweep_tol_mm));
    int k0 = std::max(initial, 1);
    if (first < k0) k0 = std::max(1, static_cast<int>(first));
    if (w.c.size() < static_cast<std::size_t>(k0) + 1) w.c.resize(static_cast<std::size_t>(k0) + 1);
    // the first samples, all checked before any interval is split (as the level-by-level order does)
    for (int i = 0; i <= k0; ++i) {
        w.c[static_cast<std::size_t>(i)] = clearance_at(cs, a, b, static_cast<double>(i) / k0, w);
        if (w.c[static_cast<std::size_t>(i)] < req) return false;
    }
    long budget = kMaxEdgeSamples;
    const Edge e{cs, a, b, motion, w, &budget};
    for (int i = 0; i < k0; ++i) {
        const double s0 = static_cast<double>(i) / k0, s1 = static_cast<double>(i + 1) / k0;
        if (!e.certify(s0, s1, w.c[static_cast<std::size_t>(i)], w.c[static_cast<std::size_t>(i) + 1], 0))
            return false;
    }
    return true;
}

void config_clearance_batch(const ConfigSpace& cs, std::size_t count, const double* q, double* out,
                            std::size_t threads) {
    const std::size_t n = cs.chain.n();
    parallel_ranges(count, threads, kMinItemsPerThread, [&](std::size_t lo, std::size_t hi) {
        EdgeWork w;
        for (std::size_t i = lo; i < hi; ++i) out[i] = config_clearance(cs, q + i * n, w);
    });
}

void edges_valid_batch(const ConfigSpace& cs, std::size_t count, const double* a, const double* b, int initial,
                       std::uint8_t* out, std::size_t threads) {
    const std::size_t n = cs.chain.n();
    parallel_ranges(count, threads, kMinEdgesPerThread, [&](std::size_t lo, std::size_t hi) {
        EdgeWork w;
        for (std::size_t i = lo; i < hi; ++i) out[i] = edge_valid(cs, a + i * n, b + i * n, initial, w) ? 1 : 0;
    });
}

}  // namespace snakeik
