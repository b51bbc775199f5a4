// TOPP-RA (snakeik/topp.hpp): on a straight 1-joint path the time-optimal trapezoid derived by hand
// (accelerate at amax, cruise at vmax, brake at amax: x(s) = min(2 a s, v^2, 2 a (S - s))); on a circle in two
// joints every constraint of the interpolation discretisation holds at every interval and the motion is at
// rest at both ends; an end velocity above the limit is uncontrollable; bad limits are bad input.
#include <algorithm>
#include <cmath>
#include <vector>

#include "check.hpp"
#include "snakeik/topp.hpp"

namespace {

using snakeik::ToppStatus;

double duration(const std::vector<double>& g, const std::vector<double>& sd) {
    double t = 0.0;
    for (std::size_t i = 0; i + 1 < g.size(); ++i)
        if (sd[i] + sd[i + 1] > 0) t += 2.0 * (g[i + 1] - g[i]) / (sd[i] + sd[i + 1]);
    return t;
}

void trapezoid() {
    const double S = 2.0, v = 0.8, a = 4.0;
    const std::size_t P = 2001;
    std::vector<double> g(P), dq(P, 1.0), ddq(P, 0.0), sd(P);
    for (std::size_t i = 0; i < P; ++i) g[i] = S * static_cast<double>(i) / (P - 1);
    snakeik::ToppWork w;
    CHECK(snakeik::topp_ra(P, 1, g.data(), dq.data(), ddq.data(), &v, &a, 0.0, 0.0, sd.data(), w) == ToppStatus::Ok);
    double worst = 0.0;
    for (std::size_t i = 0; i < P; ++i) {
        const double want = std::sqrt(std::min(std::min(2 * a * g[i], v * v), 2 * a * (S - g[i])));
        worst = std::max(worst, std::fabs(sd[i] - want));
    }
    CHECK(worst < 2e-3 * v);
    CHECK_NEAR(duration(g, sd), S / v + v / a, 2e-3 * (S / v + v / a));
}

void circle() {
    // q(s) = (cos s, sin s), s in [0, 3]: |q'| = 1, q'' = -q
    const std::size_t P = 601, d = 2;
    std::vector<double> g(P), dq(P * d), ddq(P * d), sd(P);
    const double vmax[2] = {0.8, 0.5}, amax[2] = {3.0, 2.0};
    for (std::size_t i = 0; i < P; ++i) {
        const double s = 3.0 * static_cast<double>(i) / (P - 1);
        g[i] = s;
        dq[2 * i] = -std::sin(s);
        dq[2 * i + 1] = std::cos(s);
        ddq[2 * i] = -std::cos(s);
        ddq[2 * i + 1] = -std::sin(s);
    }
    snakeik::ToppWork w;
    CHECK(snakeik::topp_ra(P, d, g.data(), dq.data(), ddq.data(), vmax, amax, 0.0, 0.0, sd.data(), w) ==
          ToppStatus::Ok);
    CHECK(sd[0] == 0.0 && sd[P - 1] == 0.0);
    bool ok = true;
    for (std::size_t i = 0; i + 1 < P; ++i) {
        const double x0 = sd[i] * sd[i], x1 = sd[i + 1] * sd[i + 1], D = g[i + 1] - g[i];
        const double u = (x1 - x0) / (2 * D);
        for (std::size_t j = 0; j < d; ++j) {
            ok = ok && std::fabs(dq[d * i + j]) * sd[i] <= vmax[j] * (1 + 1e-9);
            ok = ok && std::fabs(dq[d * i + j] * u + ddq[d * i + j] * x0) <= amax[j] * (1 + 1e-6);
            ok = ok && std::fabs(dq[d * (i + 1) + j] * u + ddq[d * (i + 1) + j] * x1) <= amax[j] * (1 + 1e-6);
        }
        ok = ok && sd[i] >= 0.0;
    }
    CHECK(ok);
    double peak = 0.0;
    for (double v : sd) peak = std::max(peak, v);
    CHECK(peak > 0.4);  // it moves (the velocity limit of joint 2 allows sd up to 0.5)
}

void refusals() {
    const std::size_t P = 11;
    std::vector<double> g(P), dq(P, 1.0), ddq(P, 0.0), sd(P);
    for (std::size_t i = 0; i < P; ++i) g[i] = 0.1 * static_cast<double>(i);
    const double one = 1.0, zero = 0.0;
    snakeik::ToppWork w;
    CHECK(snakeik::topp_ra(P, 1, g.data(), dq.data(), ddq.data(), &one, &one, 0.0, 25.0, sd.data(), w) ==
          ToppStatus::Uncontrollable);
    CHECK(std::isnan(sd[0]));
    CHECK(snakeik::topp_ra(P, 1, g.data(), dq.data(), ddq.data(), &zero, &one, 0.0, 0.0, sd.data(), w) ==
          ToppStatus::BadInput);
    CHECK(snakeik::topp_ra(1, 1, g.data(), dq.data(), ddq.data(), &one, &one, 0.0, 0.0, sd.data(), w) ==
          ToppStatus::BadInput);
}

}  // namespace

int main() {
    trapezoid();
    circle();
    refusals();
    return snakeik_test::report("test_topp");
}
