// A teleoperation loop of the ros2_control kind, without ROS: read the operator's target, update the command
// (snakeik::Teleop: exact IK closest to the last IK solution, then the velocity/acceleration clamp), write it,
// sleep until the next tick (std::chrono::steady_clock + sleep_until).
//
//   teleop_1khz [ticks]      (default 2000: two seconds)
//
// The target stream is a 20 mm/s circle inside the paper 4-link module's workspace with joint limits of
// +-2 rad.  Prints the update's wall time per tick (median, p99, max, us), the ticks whose work overran
// 1 ms and how far the command's tip trails the target at the end; exits 1 if a command left the joint
// limits or a target of the (reachable) stream was reported unreachable.  Lengths mm, angles rad.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "snakeik/kinematics.hpp"
#include "snakeik/teleop.hpp"

int main(int argc, char** argv) {
    const long ticks = argc > 1 ? std::strtol(argv[1], nullptr, 10) : 2000;
    if (ticks <= 0) {
        std::fprintf(stderr, "teleop_1khz: ticks must be a positive integer, got %s\n", argv[1]);
        return 2;
    }
    const double pi = 3.14159265358979323846;
    snakeik::Chain chain;
    chain.a = {11.0, 53.12, 11.0, 53.12};
    chain.alpha = {-pi / 2, pi / 2, -pi / 2, pi / 2};
    chain.d = {0, 0, 0, 0};
    chain.theta_offset = {0, 0, 0, 0};
    chain.lower = {-2.0, -2.0, -2.0, -2.0};
    chain.upper = {2.0, 2.0, 2.0, 2.0};
    snakeik::ShortModel model;
    if (!snakeik::make_short_model(chain, model)) {
        std::fprintf(stderr, "teleop_1khz: the chain is not a supported lead module\n");
        return 2;
    }
    const snakeik::ShortLimits limits = snakeik::make_short_limits(chain, model);
    snakeik::TeleopConfig cfg;  // no obstacles, base at the origin
    cfg.n = 4;
    cfg.rate_hz = 1000.0;
    for (int i = 0; i < 4; ++i) {
        cfg.vmax[i] = 0.838;  // rad/s, rad/s^2: ActuatorModel.default()
        cfg.amax[i] = 40.0;
        cfg.lower[i] = chain.lower[i];
        cfg.upper[i] = chain.upper[i];
    }
    snakeik::Teleop tele(cfg, model, limits, snakeik::TeleopSolver::ShortSearch, nullptr);

    std::vector<double> work_us(static_cast<std::size_t>(ticks));
    long overruns = 0, unreachable = 0, outside = 0;
    double target[3] = {};
    using clock = std::chrono::steady_clock;
    const auto period = std::chrono::microseconds(1000);
    auto next = clock::now() + period;
    for (long k = 0; k < ticks; ++k) {
        const double t = 1e-3 * static_cast<double>(k);
        // read: the operator's target (a circle of radius 20 mm at 1 rad/s, i.e. 20 mm/s)
        target[0] = 90.0 + 20.0 * std::cos(t);
        target[1] = 20.0 * std::sin(t);
        target[2] = 25.0;
        const auto start = clock::now();
        const snakeik::TeleopStatus s = tele.step(target);  // update
        const auto stop = clock::now();
        // write: tele.q() is the joint command of this tick
        unreachable += s == snakeik::TeleopStatus::Unreachable;
        for (int i = 0; i < 4; ++i) outside += tele.q()[i] < cfg.lower[i] || tele.q()[i] > cfg.upper[i];
        const double us = std::chrono::duration<double, std::micro>(stop - start).count();
        work_us[static_cast<std::size_t>(k)] = us;
        if (stop > next) ++overruns;
        std::this_thread::sleep_until(next);
        next += period;
    }
    double tip[3];
    snakeik::fk_tip(chain, tele.q(), tip);
    const double lag = std::sqrt((tip[0] - target[0]) * (tip[0] - target[0]) + (tip[1] - target[1]) * (tip[1] - target[1]) +
                                 (tip[2] - target[2]) * (tip[2] - target[2]));
    std::sort(work_us.begin(), work_us.end());
    const auto at = [&](double f) {
        return work_us[std::min(work_us.size() - 1, static_cast<std::size_t>(f * static_cast<double>(work_us.size())))];
    };
    std::printf("teleop_1khz: %ld ticks at 1 kHz; update wall time median %.2f us, p99 %.2f us, max %.2f us; "
                "%ld ticks overran 1 ms; tip %.4f mm behind the target at the end; %ld unreachable, %ld outside "
                "the limits\n",
                ticks, at(0.5), at(0.99), work_us.back(), overruns, lag, unreachable, outside);
    return unreachable == 0 && outside == 0 ? 0 : 1;
}
