#include "snakeik/exact_short.hpp"

// Placeholder: the port of snakeik.ik.exact (criterion "closest") lands here.
namespace snakeik {

bool make_short_model(const Chain&, ShortModel&) noexcept { return false; }

ShortAnswer solve_short_closest(const ShortModel&, const double*, const double*, const ClosestOptions&) noexcept {
    ShortAnswer ans;
    ans.status = Status::Unreachable;
    return ans;
}

}  // namespace snakeik
