// Forward kinematics and the position Jacobian of one configuration (the batch is a loop over it).
//
// Every function takes one configuration q (n values, rad) and writes into caller-owned memory: no
// allocation, no exception, no global state.  Lengths mm.
#pragma once

#include <cstddef>

#include "snakeik/chain.hpp"

namespace snakeik {

// Tip position: out[3], mm.
void fk_tip(const Chain& chain, const double* q, double* out) noexcept;

// Base point, every joint origin and the tip: out[(n + 1) * 3], mm (row k = origin of frame k).
void fk_points(const Chain& chain, const double* q, double* out) noexcept;

// Frames of the base, every link and the tip: out[(n + 1) * 16], row-major 4x4 each.
void fk_frames(const Chain& chain, const double* q, double* out) noexcept;

// Frame k (0 = the base, n = the tip) alone, of the chain whose base is moved by `insertion` mm along its own x
// axis first (base Tx(insertion): the insertion stage's travel from the chain's pose): out[16], row-major 4x4.
// Walks the first k links only.
void fk_frame(const Chain& chain, const double* q, std::size_t k, double insertion, double* out) noexcept;

// Position Jacobian d tip / d q: out[3 * n], row-major (3, n), mm/rad.  Column i is
// z_{i-1} x (p_tip - o_{i-1}) with z_{i-1} the axis and o_{i-1} the origin of joint i.
void jacobian(const Chain& chain, const double* q, double* out) noexcept;

}  // namespace snakeik

#include <cstddef>

namespace snakeik {

// The batches: `count` configurations q (count, n), row-major and contiguous, each through the one-configuration
// function above into its own rows of `out` (threads: see snakeik/batch.hpp; 1 = the calling thread only).
void fk_tip_batch(const Chain& chain, std::size_t count, const double* q, double* out, std::size_t threads);
void fk_points_batch(const Chain& chain, std::size_t count, const double* q, double* out, std::size_t threads);
void fk_frames_batch(const Chain& chain, std::size_t count, const double* q, double* out, std::size_t threads);
void jacobian_batch(const Chain& chain, std::size_t count, const double* q, double* out, std::size_t threads);

}  // namespace snakeik
