// A 1 kHz loop of the ros2_control kind, without ROS: read a target, solve the exact IK closest to the last
// command, write the command, sleep until the next tick (std::chrono::steady_clock + sleep_until).
//
//   stream_1khz [ticks]      (default 1000: one second)
//
// The target stream is a 20 mm/s circle inside the paper 4-link module's workspace.  Prints the solve time
// per tick (median, p99, max, in microseconds of wall time) and the ticks whose work overran 1 ms; exits 1 if any
// target was not reached.  Lengths mm, angles rad.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "snakeik/exact_short.hpp"

int main(int argc, char** argv) {
    const long ticks = argc > 1 ? std::strtol(argv[1], nullptr, 10) : 1000;
    if (ticks <= 0) {
        std::fprintf(stderr, "stream_1khz: ticks must be a positive integer, got %s\n", argv[1]);
        return 2;
    }
    const double pi = 3.14159265358979323846;
    snakeik::Chain chain;
    chain.a = {11.0, 53.12, 11.0, 53.12};
    chain.alpha = {-pi / 2, pi / 2, -pi / 2, pi / 2};
    chain.d = {0, 0, 0, 0};
    chain.theta_offset = {0, 0, 0, 0};
    chain.lower = {-pi, -pi, -pi, -pi};
    chain.upper = {pi, pi, pi, pi};
    snakeik::ShortModel model;
    if (!snakeik::make_short_model(chain, model)) {
        std::fprintf(stderr, "stream_1khz: the chain is not a supported lead module\n");
        return 2;
    }
    snakeik::ClosestOptions opt;  // tol 1e-6 mm, stay near the last command
    double command[4] = {0.3, -0.4, 0.5, 0.6};
    std::vector<double> work_us(static_cast<std::size_t>(ticks));
    long overruns = 0, unreached = 0;

    using clock = std::chrono::steady_clock;
    const auto period = std::chrono::microseconds(1000);
    auto next = clock::now() + period;
    for (long k = 0; k < ticks; ++k) {
        const double t = 1e-3 * static_cast<double>(k);
        // read: the operator's target (a circle of radius 20 mm at 1 rad/s, i.e. 20 mm/s)
        const double target[3] = {90.0 + 20.0 * std::cos(t), 20.0 * std::sin(t), 25.0};
        const auto start = clock::now();
        const snakeik::ShortAnswer ans = snakeik::solve_short_closest(model, target, command, opt);
        const auto stop = clock::now();
        // write: the joint command (here: kept as the next reference)
        if (ans.status == snakeik::Status::Reached) {
            std::copy(ans.q, ans.q + 4, command);
        } else {
            ++unreached;
        }
        const double us = std::chrono::duration<double, std::micro>(stop - start).count();
        work_us[static_cast<std::size_t>(k)] = us;
        if (stop > next) ++overruns;
        std::this_thread::sleep_until(next);
        next += period;
    }
    std::sort(work_us.begin(), work_us.end());
    const auto at = [&](double f) {
        return work_us[std::min(work_us.size() - 1, static_cast<std::size_t>(f * static_cast<double>(work_us.size())))];
    };
    std::printf("stream_1khz: %ld ticks at 1 kHz; solve wall time median %.2f us, p99 %.2f us, max %.2f us; "
                "%ld ticks overran 1 ms; %ld targets not reached\n",
                ticks, at(0.5), at(0.99), work_us.back(), overruns, unreached);
    return unreached == 0 ? 0 : 1;
}
