// The teleoperation tick (snakeik/teleop.hpp): the commands' finite differences never exceed the velocity and
// acceleration limits (|dq| <= vmax dt, |d2q| <= amax dt^2) and never leave the joint limits, on streams that
// move smoothly, jump and leave the workspace; a fixed reachable target is reached exactly (checked by the DH
// chain of snakeik/kinematics.hpp) and then tracked; an unreachable one says so with its distance; joint
// limits narrower than a full turn (the search) and the 2n-link solver; the obstacle guard brakes before a
// sphere and keeps the clearance.  Lengths mm, angles rad.
#include <cmath>
#include <cstdio>
#include <vector>

#include "chains.hpp"
#include "check.hpp"
#include "snakeik/kinematics.hpp"
#include "snakeik/teleop.hpp"

namespace {

using snakeik::Chain;
using snakeik::Teleop;
using snakeik::TeleopConfig;
using snakeik::TeleopStatus;

using snakeik_test::kPi;
using snakeik_test::snake;


TeleopConfig config(const Chain& c) {
    TeleopConfig cfg;
    cfg.n = static_cast<int>(c.n());
    for (int i = 0; i < cfg.n; ++i) {
        cfg.vmax[i] = 0.838;
        cfg.amax[i] = 40.0;
        cfg.lower[i] = c.lower[i];
        cfg.upper[i] = c.upper[i];
        cfg.a[i] = c.a[i];
        cfg.d[i] = c.d[i];
        cfg.ca[i] = std::cos(c.alpha[i]);
        cfg.sa[i] = std::sin(c.alpha[i]);
        cfg.off[i] = c.theta_offset[i];
    }
    for (int i = cfg.n - 1; i >= 0; --i) cfg.reach[i] = c.a[i] + (i + 1 < cfg.n ? cfg.reach[i + 1] : 0.0);
    return cfg;
}

double tip_distance(const Chain& c, const double* q, const double* p) {
    double t[3];
    snakeik::fk_tip(c, q, t);
    return std::sqrt((t[0] - p[0]) * (t[0] - p[0]) + (t[1] - p[1]) * (t[1] - p[1]) + (t[2] - p[2]) * (t[2] - p[2]));
}

// Runs a smooth stream with a jump and an excursion beyond reach; checks the limits every tick.
void limits_hold(const Chain& c, Teleop& t, const TeleopConfig& cfg) {
    const int n = cfg.n;
    const double dt = 1.0 / cfg.rate_hz;
    std::vector<double> prev(t.q(), t.q() + n), prev2 = prev;
    int unreachable = 0, bad_v = 0, bad_a = 0, outside = 0;
    for (int k = 0; k < 3000; ++k) {
        double q[snakeik::kTeleopMaxJoints];
        for (int i = 0; i < n; ++i) q[i] = 0.6 * std::sin(0.002 * k + i) * std::fmin(1.0, cfg.upper[i]);
        double p[3];
        snakeik::fk_tip(c, q, p);
        if (k > 1000 && k < 1200) p[0] *= 2.5;  // beyond reach
        if (k >= 2000) p[2] += 15.0;             // a jump
        const TeleopStatus s = t.step(p);
        unreachable += s == TeleopStatus::Unreachable;
        for (int i = 0; i < n; ++i) {
            const double dq = t.q()[i] - prev[i], d2q = t.q()[i] - 2 * prev[i] + prev2[i];
            bad_v += std::fabs(dq) > cfg.vmax[i] * dt * (1 + 1e-9);
            bad_a += std::fabs(d2q) > cfg.amax[i] * dt * dt * (1 + 1e-9) + 1e-15;
            const bool out = t.q()[i] < cfg.lower[i] - 1e-12 || t.q()[i] > cfg.upper[i] + 1e-12;
            if (out && outside < 3) std::printf("n %d tick %d joint %d q %.17g limits [%g, %g]\n", n, k, i, t.q()[i], cfg.lower[i], cfg.upper[i]);
            outside += out;
        }
        prev2 = prev;
        prev.assign(t.q(), t.q() + n);
    }
    CHECK(bad_v == 0);
    CHECK(bad_a == 0);
    CHECK(outside == 0);
    CHECK(unreachable > 0);
    CHECK(t.ticks() == 3000);
}

void reaches_a_fixed_target(const Chain& c, Teleop& t) {
    double q[snakeik::kTeleopMaxJoints] = {0.2, -0.3, 0.25, 0.4, 0.1, -0.2, 0.3, 0.2};
    double p[3];
    snakeik::fk_tip(c, q, p);
    TeleopStatus s = TeleopStatus::Moving;
    for (int k = 0; k < 5000 && s != TeleopStatus::Tracking; ++k) s = t.step(p);
    CHECK(s == TeleopStatus::Tracking);
    CHECK(t.reachable());
    CHECK(tip_distance(c, t.q(), p) <= 1e-6);
    // and beyond reach: heading for the nearest reachable point, which is not the target
    p[0] *= 3.0;
    s = t.step(p);
    CHECK(s == TeleopStatus::Unreachable);
    CHECK(!t.reachable() && t.error_mm() > 1.0);
}

void guard_brakes(const Chain& c) {
    snakeik::ShortModel m;
    CHECK(snakeik::make_short_model(c, m));
    const snakeik::ShortLimits lim = snakeik::make_short_limits(c, m);
    TeleopConfig cfg = config(c);
    // a sphere on the straight path from the home posture toward a bent one
    double q1[4] = {0.8, 0.0, 0.0, 0.0}, p1[3], qh[4] = {0.4, 0.0, 0.0, 0.0}, ph[3];
    snakeik::fk_tip(c, q1, p1);
    snakeik::fk_tip(c, qh, ph);
    cfg.centers = {ph[0], ph[1], ph[2]};
    cfg.radii = {4.0};
    cfg.required_mm = 1.0;
    Teleop t(cfg, m, lim, snakeik::TeleopSolver::ShortClosest, nullptr);
    CHECK(t.clearance_mm(t.q()) > 1.0);
    int blocked = 0;
    double worst = 1e300;
    for (int k = 0; k < 2000; ++k) {
        blocked += t.step(p1) == TeleopStatus::Blocked;
        worst = std::fmin(worst, t.clearance_mm(t.q()));
    }
    CHECK(blocked > 0);
    CHECK(worst > cfg.required_mm);
}

}  // namespace

int main() {
    for (double half : {kPi, 0.3, 2.0}) {
        const Chain c = snake(2, half);
        snakeik::ShortModel m;
        CHECK(snakeik::make_short_model(c, m));
        const snakeik::ShortLimits lim = snakeik::make_short_limits(c, m);
        const auto kind = m.full_turn ? snakeik::TeleopSolver::ShortClosest : snakeik::TeleopSolver::ShortSearch;
        const TeleopConfig cfg = config(c);
        Teleop t(cfg, m, lim, kind, nullptr);
        limits_hold(c, t, cfg);
        Teleop u(cfg, m, lim, kind, nullptr);
        if (half > 1.0) reaches_a_fixed_target(c, u);
    }
    {
        const Chain c = snake(4, kPi);  // 8 links: the 2n-link solver
        snakeik::LongModel lm;
        CHECK(snakeik::make_long_model(c, lm));
        const TeleopConfig cfg = config(c);
        Teleop t(cfg, lm, nullptr);
        limits_hold(c, t, cfg);
        Teleop u(cfg, lm, nullptr);
        reaches_a_fixed_target(c, u);
    }
    guard_brakes(snake(2, kPi));
    return snakeik_test::report("test_teleop");
}
