// The teleoperation loop at 1 kHz in C++ for benchmarks/bench_realtime.py: read a target of a recorded stream,
// update the command (snakeik::Teleop), write it, sleep until the next period (steady_clock + sleep_until).
//
//   teleop_rt STREAM HALF_RAD OUT      STREAM: float64 (N, 3) targets, mm (raw, little-endian);
//                                      HALF_RAD: joint limits +-HALF_RAD (pi or more: full turns);
//                                      OUT: float64 (N, 3) per tick: update CPU time, update wall time,
//                                      lateness of the tick's end after its 1 ms deadline (ns; <= 0: met).
//
// The robot is the paper's 4-link lead module with ActuatorModel.default()'s limits (0.838 rad/s, 40 rad/s^2).
// Exit 0, or 2 for bad arguments.
#include <time.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "snakeik/teleop.hpp"

namespace {
double thread_cpu_ns() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return 1e9 * static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec);
}
}  // namespace

int main(int argc, char** argv) {
    if (argc != 4) {
        std::fprintf(stderr, "usage: teleop_rt STREAM HALF_RAD OUT\n");
        return 2;
    }
    std::FILE* in = std::fopen(argv[1], "rb");
    if (in == nullptr) {
        std::fprintf(stderr, "teleop_rt: cannot read %s\n", argv[1]);
        return 2;
    }
    std::vector<double> targets;
    double buf[3];
    while (std::fread(buf, sizeof(double), 3, in) == 3) targets.insert(targets.end(), buf, buf + 3);
    std::fclose(in);
    const double half = std::strtod(argv[2], nullptr);
    if (!(half > 0.0) || targets.empty()) {
        std::fprintf(stderr, "teleop_rt: HALF_RAD must be > 0 and STREAM must hold targets\n");
        return 2;
    }
    const double pi = 3.14159265358979323846;
    snakeik::Chain chain;
    chain.a = {11.0, 53.12, 11.0, 53.12};
    chain.alpha = {-pi / 2, pi / 2, -pi / 2, pi / 2};
    chain.d = {0, 0, 0, 0};
    chain.theta_offset = {0, 0, 0, 0};
    const double h = half >= pi ? pi : half;
    chain.lower = {-h, -h, -h, -h};
    chain.upper = {h, h, h, h};
    snakeik::ShortModel model;
    if (!snakeik::make_short_model(chain, model)) return 2;
    const snakeik::ShortLimits limits = snakeik::make_short_limits(chain, model);
    snakeik::TeleopConfig cfg;
    cfg.n = 4;
    for (int i = 0; i < 4; ++i) {
        cfg.vmax[i] = 0.838;
        cfg.amax[i] = 40.0;
        cfg.lower[i] = chain.lower[i];
        cfg.upper[i] = chain.upper[i];
    }
    const auto kind = model.full_turn ? snakeik::TeleopSolver::ShortClosest : snakeik::TeleopSolver::ShortSearch;
    snakeik::Teleop tele(cfg, model, limits, kind, nullptr);

    const std::size_t n = targets.size() / 3;
    std::vector<double> out(3 * n);
    using clock = std::chrono::steady_clock;
    const auto period = std::chrono::microseconds(1000);
    auto deadline = clock::now() + period;
    for (std::size_t k = 0; k < n; ++k) {
        const auto w0 = clock::now();
        const double c0 = thread_cpu_ns();
        tele.step(&targets[3 * k]);  // read (the stream) -> update
        const double c1 = thread_cpu_ns();
        const auto w1 = clock::now();  // write: tele.q()
        out[3 * k] = c1 - c0;
        out[3 * k + 1] = static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(w1 - w0).count());
        out[3 * k + 2] =
            static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(w1 - deadline).count());
        std::this_thread::sleep_until(deadline);
        deadline += period;
    }
    std::FILE* f = std::fopen(argv[3], "wb");
    if (f == nullptr || std::fwrite(out.data(), sizeof(double), out.size(), f) != out.size()) {
        std::fprintf(stderr, "teleop_rt: cannot write %s\n", argv[3]);
        return 2;
    }
    std::fclose(f);
    return 0;
}
