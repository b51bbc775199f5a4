// Mesh obstacles: distances and signs on a cube by hand, the tree against brute force on a sphere mesh,
// capsule clearance (exact and the conservative path) and the refusal of bad meshes.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <stdexcept>
#include <utility>
#include <vector>

#include "check.hpp"
#include "snakeik/mesh.hpp"
#include "snakeik/mesh_field.hpp"

namespace {

using snakeik::Mesh;
using snakeik::MeshInterior;

// The cube [0, 10]^3, 12 triangles, counter-clockwise seen from outside.
const std::vector<double> kCubeV = {0, 0, 0, 10, 0, 0, 10, 10, 0, 0, 10, 0, 0, 0, 10, 10, 0, 10, 10, 10, 10, 0, 10, 10};
const std::vector<std::int64_t> kCubeF = {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4,
                                          1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7};

Mesh cube(MeshInterior interior) { return Mesh(kCubeV.data(), 8, kCubeF.data(), 12, interior); }

bool throws(const std::vector<double>& v, const std::vector<std::int64_t>& f, MeshInterior interior) {
    try {
        Mesh m(v.data(), v.size() / 3, f.data(), f.size() / 3, interior);
    } catch (const std::invalid_argument&) {
        return true;
    }
    return false;
}

void cube_distances_by_hand() {
    const Mesh m = cube(MeshInterior::Solid);
    CHECK_NEAR(m.volume(), 1000.0, 1e-9);
    const double above[3] = {5, 5, 20}, inside[3] = {5, 5, 5}, corner_in[3] = {1, 2, 3};
    const double edge[3] = {13, 14, 5}, vertex[3] = {13, 14, 15}, on_face[3] = {10, 4, 4};
    CHECK_NEAR(m.signed_distance(above), 10.0, 1e-12);
    CHECK_NEAR(m.signed_distance(inside), -5.0, 1e-12);
    CHECK_NEAR(m.signed_distance(corner_in), -1.0, 1e-12);
    CHECK_NEAR(m.signed_distance(edge), 5.0, 1e-12);  // nearest the edge x = 10, y = 10
    CHECK_NEAR(m.signed_distance(vertex), std::sqrt(50.0), 1e-12);
    CHECK_NEAR(m.signed_distance(on_face), 0.0, 1e-12);
    double c[3];
    CHECK_NEAR(m.closest_point(vertex, c), std::sqrt(50.0), 1e-12);
    CHECK_NEAR(c[0], 10.0, 1e-12), CHECK_NEAR(c[1], 10.0, 1e-12), CHECK_NEAR(c[2], 10.0, 1e-12);
    // a lumen: the same surface, free inside
    const Mesh lumen = cube(MeshInterior::Free);
    CHECK_NEAR(lumen.signed_distance(inside), 5.0, 1e-12);
    CHECK_NEAR(lumen.signed_distance(above), -10.0, 1e-12);
    // only the surface: unsigned
    const Mesh skin = cube(MeshInterior::Surface);
    CHECK_NEAR(skin.signed_distance(inside), 5.0, 1e-12);
}

void cube_capsules_by_hand() {
    const Mesh m = cube(MeshInterior::Solid);
    const double r = 1.5;
    const double a1[3] = {-5, 5, 5}, b1[3] = {15, 5, 5};  // through the middle: deepest 5 at the center
    CHECK_NEAR(m.capsule_clearance(a1, b1, r, 0.0), -5.0 - r, 1e-6);
    const double a2[3] = {-2, 13, 4}, b2[3] = {12, 13, 6};  // above the face y = 10, parallel to it
    CHECK_NEAR(m.capsule_clearance(a2, b2, r, 0.0), 3.0 - r, 1e-12);
    const double a3[3] = {2, 5, 5}, b3[3] = {8, 5, 5};  // inside: min(x, 10 - x, 5) peaks at 5
    CHECK_NEAR(m.capsule_clearance(a3, b3, r, 0.0), -5.0 - r, 1e-6);
    const double a4[3] = {5, 5, 2}, b4[3] = {5, 5, 4};  // inside: the depth grows with z up to 4
    CHECK_NEAR(m.capsule_clearance(a4, b4, r, 0.0), -4.0 - r, 1e-6);
    const double a5[3] = {12, 12, 12}, b5[3] = {20, 12, 12};  // off the corner (10, 10, 10)
    CHECK_NEAR(m.capsule_clearance(a5, b5, r, 0.0), std::sqrt(12.0) - r, 1e-12);
    const double a6[3] = {10, 3, 3}, b6[3] = {20, 3, 3};  // touching the face x = 10 from outside
    CHECK_NEAR(m.capsule_clearance(a6, b6, r, 0.0), -r, 1e-6);
    // the conservative path: never above the exact value, at most the tolerance below it
    for (double tol : {0.01, 0.5, 2.0}) {
        for (const auto& ab : {std::make_pair(a1, b1), std::make_pair(a2, b2), std::make_pair(a3, b3),
                               std::make_pair(a4, b4), std::make_pair(a5, b5)}) {
            const double exact = m.capsule_clearance(ab.first, ab.second, r, 0.0);
            const double fast = m.capsule_clearance(ab.first, ab.second, r, tol);
            CHECK(fast <= exact + 1e-6);
            CHECK(fast >= exact - tol - 1e-6);
        }
    }
}

// An icosphere of radius R (subdivided `levels` times), outward.
void icosphere(double R, int levels, std::vector<double>& v, std::vector<std::int64_t>& f) {
    const double t = (1.0 + std::sqrt(5.0)) / 2.0;
    v = {-1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, 0, 0, -1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, t, 0, -1, t, 0, 1, -t, 0, -1, -t, 0, 1};
    f = {0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8,
         3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1};
    for (int l = 0; l < levels; ++l) {
        std::map<std::pair<std::int64_t, std::int64_t>, std::int64_t> mid;
        auto midpoint = [&](std::int64_t a, std::int64_t b) {
            const auto key = std::make_pair(std::min(a, b), std::max(a, b));
            const auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            for (int k = 0; k < 3; ++k) v.push_back(0.5 * (v[3 * a + k] + v[3 * b + k]));
            const auto id = static_cast<std::int64_t>(v.size() / 3 - 1);
            mid[key] = id;
            return id;
        };
        std::vector<std::int64_t> g;
        for (std::size_t i = 0; i < f.size(); i += 3) {
            const auto a = f[i], b = f[i + 1], c = f[i + 2];
            const auto ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
            g.insert(g.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
        }
        f = g;
    }
    for (std::size_t i = 0; i < v.size(); i += 3) {
        const double n = std::sqrt(v[i] * v[i] + v[i + 1] * v[i + 1] + v[i + 2] * v[i + 2]);
        for (int k = 0; k < 3; ++k) v[i + k] *= R / n;
    }
}

// Brute force over every triangle, through a one-triangle mesh each (the Surface kind: unsigned).
double brute_segment(const std::vector<double>& v, const std::vector<std::int64_t>& f, const double* a,
                     const double* b) {
    double best = INFINITY;
    for (std::size_t i = 0; i < f.size(); i += 3) {
        const std::vector<double> tri = {v[3 * f[i]], v[3 * f[i] + 1], v[3 * f[i] + 2], v[3 * f[i + 1]], v[3 * f[i + 1] + 1],
                                         v[3 * f[i + 1] + 2], v[3 * f[i + 2]], v[3 * f[i + 2] + 1], v[3 * f[i + 2] + 2]};
        const std::int64_t one[3] = {0, 1, 2};
        const Mesh m(tri.data(), 3, one, 1, MeshInterior::Surface);
        best = std::min(best, m.segment_distance(a, b, 0.0));
    }
    return best;
}

void tree_equals_brute_force_on_a_sphere() {
    std::vector<double> v;
    std::vector<std::int64_t> f;
    icosphere(30.0, 3, v, f);  // 1,280 triangles
    const Mesh m(v.data(), v.size() / 3, f.data(), f.size() / 3, MeshInterior::Solid);
    CHECK(m.face_count() == 1280);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-60.0, 60.0);
    int signs_ok = 0, tested = 0;
    for (int i = 0; i < 200; ++i) {
        const double a[3] = {u(rng), u(rng), u(rng)}, b[3] = {a[0] + 0.3 * u(rng), a[1] + 0.3 * u(rng), a[2] + 0.3 * u(rng)};
        CHECK_NEAR(m.segment_distance(a, b, 0.0), brute_segment(v, f, a, b), 1e-9);
        const double tol = 0.25;
        const double lower = m.segment_distance(a, b, tol), exact = m.segment_distance(a, b, 0.0);
        CHECK(lower <= exact && lower >= exact - tol);
        // inside the inscribed sphere of the facets (> 0.98 R) is inside; beyond R is outside
        const double r = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        if (r < 25.0 || r > 30.0) {
            ++tested;
            const double sd = m.signed_distance(a);
            signs_ok += (r < 25.0) == (sd < 0.0);
        }
    }
    CHECK(tested > 100);
    CHECK(signs_ok == tested);
    // a capsule through the center: the deepest point is the center, at the facets' inscribed distance
    const double a[3] = {-50, 0.1, 0.2}, b[3] = {50, 0.1, 0.2};
    const double zero[3] = {0, 0.1, 0.2};
    CHECK_NEAR(m.capsule_clearance(a, b, 2.0, 0.0), m.signed_distance(zero) - 2.0, 1e-6);
}

void bad_meshes_are_refused() {
    std::vector<std::int64_t> open(kCubeF.begin(), kCubeF.end() - 3);  // one triangle missing
    CHECK(throws(kCubeV, open, MeshInterior::Solid));
    CHECK(!throws(kCubeV, open, MeshInterior::Surface));
    std::vector<std::int64_t> flipped = kCubeF;
    std::swap(flipped[1], flipped[2]);  // one face against its neighbours
    CHECK(throws(kCubeV, flipped, MeshInterior::Solid));
    std::vector<std::int64_t> inward = kCubeF;
    for (std::size_t i = 0; i < inward.size(); i += 3) std::swap(inward[i + 1], inward[i + 2]);
    CHECK(throws(kCubeV, inward, MeshInterior::Solid));
    CHECK(!throws(kCubeV, inward, MeshInterior::Surface));
    std::vector<std::int64_t> outside = kCubeF;
    outside[4] = 8;
    CHECK(throws(kCubeV, outside, MeshInterior::Surface));
    std::vector<double> nan = kCubeV;
    nan[5] = NAN;
    CHECK(throws(nan, kCubeF, MeshInterior::Surface));
    CHECK(throws(kCubeV, {}, MeshInterior::Surface));
    CHECK(throws(kCubeV, {0, 0, 1}, MeshInterior::Surface));
}

void field_bounds_are_conservative_and_tight() {
    std::vector<double> v;
    std::vector<std::int64_t> f;
    icosphere(30.0, 4, v, f);  // 5,120 triangles
    const Mesh m(v.data(), v.size() / 3, f.data(), f.size() / 3, MeshInterior::Solid);
    const snakeik::MeshField field(m, 1.0, 20.0, 4.0);
    CHECK(field.exact_nodes() > 0 && field.exact_nodes() < field.node_count());
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(-70.0, 70.0);
    int near = 0;
    for (int i = 0; i < 3000; ++i) {
        const double a[3] = {u(rng), u(rng), u(rng)};
        const double b[3] = {a[0] + 0.4 * u(rng), a[1] + 0.4 * u(rng), a[2] + 0.4 * u(rng)};
        const double exact = m.capsule_clearance(a, b, 2.0, 0.0);
        const double lower = field.capsule_lower_bound(a, b, 2.0);
        CHECK(lower <= exact + 1e-6);
        // with a ceiling (a caller's running minimum) the answer stays a lower bound, whatever the ceiling
        for (double ceiling : {exact - 5.0, exact - 0.5, exact + 0.5, -1.0, 0.0, 10.0})
            CHECK(field.capsule_lower_bound(a, b, 2.0, ceiling) <= exact + 1e-6);
        if (std::fabs(exact + 2.0) < field.band_mm()) {  // the axis comes within the band of the surface
            ++near;
            CHECK(lower >= exact - field.error_mm() - 1e-6);
        }
        const double p = field.lower_bound(a), sd = m.signed_distance(a);
        CHECK(p <= sd + 1e-6);
    }
    CHECK(near > 100);
    bool threw = false;
    try {
        snakeik::MeshField bad(m, 0.0, 1.0, 1.0);
    } catch (const std::invalid_argument&) {
        threw = true;
    }
    CHECK(threw);
}

}  // namespace

int main() {
    cube_distances_by_hand();
    cube_capsules_by_hand();
    tree_equals_brute_force_on_a_sphere();
    bad_meshes_are_refused();
    field_bounds_are_conservative_and_tight();
    return snakeik_test::report("test_mesh");
}
