// Aiming the tool from C++: point the paper 4-link module's tool at a lesion from a standoff, the insertion
// stage solved as the fifth joint (snakeik/aim.hpp, docs/aiming.md).
//
//   aim_lesion [directions]      (default 12: tool directions on a cone of 0.3 rad around -z)
//
// For each direction u the tip target is lesion - standoff * u with the tool axis u.  Prints the number of exact
// solutions, the chosen pose (joints rad, stage mm) and its errors; checks every reached pose by forward
// kinematics (snakeik/kinematics.hpp, the stage moving the chain along x) and exits 1 if one misses the target
// by more than 1e-6 mm or the direction by more than 1e-6 rad, 0 otherwise.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "snakeik/aim.hpp"
#include "snakeik/kinematics.hpp"

int main(int argc, char** argv) {
    const long count = argc > 1 ? std::strtol(argv[1], nullptr, 10) : 12;
    if (count <= 0) {
        std::fprintf(stderr, "aim_lesion: directions must be a positive integer, got %s\n", argv[1]);
        return 2;
    }
    const double pi = 3.14159265358979323846, inf = std::numeric_limits<double>::infinity();
    snakeik::Chain chain;
    chain.a = {11.0, 53.12, 11.0, 53.12};
    chain.alpha = {-pi / 2, pi / 2, -pi / 2, pi / 2};
    chain.d = {0, 0, 0, 0};
    chain.theta_offset = {0, 0, 0, 0};
    chain.lower = {-pi, -pi, -pi, -pi};
    chain.upper = {pi, pi, pi, pi};
    snakeik::AimModel model;
    if (!snakeik::make_aim_model(chain, -inf, inf, model)) {
        std::fprintf(stderr, "aim_lesion: the chain is not a 4-link module of the exact solver's form\n");
        return 2;
    }
    const double lesion[3] = {40.0, 30.0, -40.0}, standoff = 20.0;
    const double reference[5] = {0, 0, 0, 0, 0};  // q1..q4 rad, stage mm
    snakeik::AimOptions opt;                      // criterion closest, tolerances 1e-6 mm and 1e-6 rad
    int bad = 0, reached = 0;
    for (long k = 0; k < count; ++k) {
        const double az = 2.0 * pi * static_cast<double>(k) / static_cast<double>(count), tilt = 0.3;
        const double u[3] = {std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az), -std::cos(tilt)};
        const double target[3] = {lesion[0] - standoff * u[0], lesion[1] - standoff * u[1], lesion[2] - standoff * u[2]};
        const snakeik::AimAnswer a = snakeik::aim_short(model, target, u, reference, opt);
        const bool ok = a.status == snakeik::Status::Reached;
        reached += ok ? 1 : 0;
        if (ok) {
            double f[5 * 16];
            snakeik::fk_frames(chain, a.q, f);  // frame 4 = the tip frame; its x axis is the tool axis
            const double* t = f + 4 * 16;
            const double e = std::sqrt((t[3] + a.s - target[0]) * (t[3] + a.s - target[0]) +
                                       (t[7] - target[1]) * (t[7] - target[1]) + (t[11] - target[2]) * (t[11] - target[2]));
            const double c = t[0] * u[0] + t[4] * u[1] + t[8] * u[2];
            if (!(e <= 1e-6 && std::acos(std::fmin(1.0, c)) <= 1e-6)) ++bad;
        }
        std::printf("direction %2ld: %s, %d solutions, q = (%+.4f, %+.4f, %+.4f, %+.4f) rad, stage %+.3f mm, "
                    "errors %.2g mm %.2g rad\n",
                    k, ok ? "reached" : "unreachable", a.solutions, a.q[0], a.q[1], a.q[2], a.q[3], a.s, a.error_mm,
                    a.error_rad);
    }
    std::printf("%d of %ld directions reached\n", reached, count);
    return bad == 0 ? 0 : 1;
}
