#include "snakeik/exact_batch.hpp"

#include "snakeik/batch.hpp"

namespace snakeik {

void solve_short_closest_batch(const ShortModel& m, std::size_t count, const BatchIO& io, const ClosestOptions& opt,
                               std::size_t threads) {
    const auto n = static_cast<std::size_t>(m.n);
    parallel_for(count, threads, [&](std::size_t i) {
        const double* ref = io.reference + (io.ref_rows == 1 ? 0 : i * n);
        const ShortAnswer ans = solve_short_closest(m, io.targets + 3 * i, ref, opt);
        for (std::size_t k = 0; k < n; ++k) io.q[i * n + k] = ans.q[k];
        for (std::size_t k = 0; k < 3; ++k) io.tip[3 * i + k] = ans.tip[k];
        io.error_mm[i] = ans.error_mm;
        io.status[i] = static_cast<std::int8_t>(ans.status);
    });
}

}  // namespace snakeik
