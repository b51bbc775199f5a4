#include "snakeik/kinematics.hpp"

#include <cmath>
#include <cstddef>

namespace snakeik {
namespace {

// The running frame of a chain walk: columns x, y, z of the rotation and the origin p.
struct Frame {
    double x[3], y[3], z[3], p[3];
};

Frame base_frame(const Chain& c) noexcept {
    const auto& B = c.base;
    Frame f{};
    for (int r = 0; r < 3; ++r) {
        f.x[r] = B[4 * r + 0];
        f.y[r] = B[4 * r + 1];
        f.z[r] = B[4 * r + 2];
        f.p[r] = B[4 * r + 3];
    }
    return f;
}

// One link: Rz(theta) Tz(d) Tx(a) Rx(alpha) applied to the running frame (Eq. 14).
inline void step(Frame& f, double theta, double a, double d, double ca, double sa) noexcept {
    const double c = std::cos(theta), s = std::sin(theta);
    double u[3], v[3];
    for (int r = 0; r < 3; ++r) {
        u[r] = c * f.x[r] + s * f.y[r];  // Rz(theta) moves x and y
        v[r] = c * f.y[r] - s * f.x[r];
    }
    for (int r = 0; r < 3; ++r) {
        f.p[r] += a * u[r] + d * f.z[r];
        f.x[r] = u[r];
        const double zr = f.z[r];
        f.y[r] = ca * v[r] + sa * zr;  // then Rx(alpha)
        f.z[r] = ca * zr - sa * v[r];
    }
}

// The frame as a row-major 4x4 into T[16].
inline void write_frame(const Frame& f, double* T) noexcept {
    for (int r = 0; r < 3; ++r) {
        T[4 * r + 0] = f.x[r];
        T[4 * r + 1] = f.y[r];
        T[4 * r + 2] = f.z[r];
        T[4 * r + 3] = f.p[r];
    }
    T[12] = T[13] = T[14] = 0.0;
    T[15] = 1.0;
}

template <class Visit>
void walk(const Chain& c, const double* q, Visit&& visit) noexcept {
    Frame f = base_frame(c);
    visit(std::size_t{0}, f);
    const std::size_t n = c.n();
    for (std::size_t i = 0; i < n; ++i) {
        step(f, q[i] + c.theta_offset[i], c.a[i], c.d[i], std::cos(c.alpha[i]), std::sin(c.alpha[i]));
        visit(i + 1, f);
    }
}

}  // namespace

void fk_tip(const Chain& chain, const double* q, double* out) noexcept {
    walk(chain, q, [&](std::size_t k, const Frame& f) {
        if (k == chain.n()) {
            out[0] = f.p[0];
            out[1] = f.p[1];
            out[2] = f.p[2];
        }
    });
}

void fk_points(const Chain& chain, const double* q, double* out) noexcept {
    walk(chain, q, [&](std::size_t k, const Frame& f) {
        out[3 * k + 0] = f.p[0];
        out[3 * k + 1] = f.p[1];
        out[3 * k + 2] = f.p[2];
    });
}

void fk_frames(const Chain& chain, const double* q, double* out) noexcept {
    walk(chain, q, [&](std::size_t k, const Frame& f) { write_frame(f, out + 16 * k); });
}

void fk_frame(const Chain& chain, const double* q, std::size_t k, double insertion, double* out) noexcept {
    Frame f = base_frame(chain);
    for (int r = 0; r < 3; ++r) f.p[r] += insertion * f.x[r];
    const std::size_t stop = k < chain.n() ? k : chain.n();
    for (std::size_t i = 0; i < stop; ++i)
        step(f, q[i] + chain.theta_offset[i], chain.a[i], chain.d[i], std::cos(chain.alpha[i]), std::sin(chain.alpha[i]));
    write_frame(f, out);
}

void jacobian(const Chain& chain, const double* q, double* out) noexcept {
    const std::size_t n = chain.n();
    double tip[3];
    fk_tip(chain, q, tip);
    // second walk: column i from the axis z and origin p of frame i (joint i + 1's)
    walk(chain, q, [&](std::size_t k, const Frame& f) {
        if (k == n) return;
        const double dx = tip[0] - f.p[0], dy = tip[1] - f.p[1], dz = tip[2] - f.p[2];
        out[0 * n + k] = f.z[1] * dz - f.z[2] * dy;
        out[1 * n + k] = f.z[2] * dx - f.z[0] * dz;
        out[2 * n + k] = f.z[0] * dy - f.z[1] * dx;
    });
}

}  // namespace snakeik

#include "snakeik/batch.hpp"

namespace snakeik {

void fk_tip_batch(const Chain& chain, std::size_t count, const double* q, double* out, std::size_t threads) {
    const std::size_t n = chain.n();
    parallel_for(count, threads, [&](std::size_t i) { fk_tip(chain, q + i * n, out + 3 * i); });
}

void fk_points_batch(const Chain& chain, std::size_t count, const double* q, double* out, std::size_t threads) {
    const std::size_t n = chain.n();
    parallel_for(count, threads, [&](std::size_t i) { fk_points(chain, q + i * n, out + 3 * (n + 1) * i); });
}

void fk_frames_batch(const Chain& chain, std::size_t count, const double* q, double* out, std::size_t threads) {
    const std::size_t n = chain.n();
    parallel_for(count, threads, [&](std::size_t i) { fk_frames(chain, q + i * n, out + 16 * (n + 1) * i); });
}

void jacobian_batch(const Chain& chain, std::size_t count, const double* q, double* out, std::size_t threads) {
    const std::size_t n = chain.n();
    parallel_for(count, threads, [&](std::size_t i) { jacobian(chain, q + i * n, out + 3 * n * i); });
}

}  // namespace snakeik
