// Follow-the-lead module steps (snakeik/follow.hpp) on a 12-module snake along a path that runs straight and
// then bends along a circle: every via-point lies on the path and on the lead's reachable set (its gap is 0),
// the lead's tip reaches it (checked by the DH chain of snakeik/kinematics.hpp), every module boundary lands on
// the frame the boundary `lead_modules` ahead had one step earlier while the modules leaving the stage are
// straight (docs/follow_the_lead.md), and a step at the path's end changes nothing.  Leads of 1 module (2
// links, solve_short_closest), 2 (4 links) and 3 (6 links, solve_long_closest).  Lengths mm, angles rad.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "chains.hpp"
#include "check.hpp"
#include "snakeik/follow.hpp"
#include "snakeik/kinematics.hpp"

namespace {

using snakeik::Chain;
using snakeik::FollowConfig;
using snakeik::FollowLead;

using snakeik_test::snake;
constexpr double kL = 11.0 + 53.12;
constexpr int kModules = 12;


// 100 mm straight along +x from the origin, then a circle of radius 500 mm bending toward +y and down in z.
void bent_path(std::vector<double>& path, std::vector<double>& cum) {
    for (int i = 0; i <= 20; ++i) path.insert(path.end(), {5.0 * i, 0.0, 0.0});
    const double R = 500.0;
    for (int i = 1; i <= 400; ++i) {
        const double phi = 0.005 * i;  // 2 rad of arc
        path.insert(path.end(), {100.0 + R * std::sin(phi), R * (1 - std::cos(phi)) * 0.8, -R * (1 - std::cos(phi)) * 0.6});
    }
    cum.assign(path.size() / 3, 0.0);
    for (std::size_t k = 1; k < cum.size(); ++k) {
        const double* a = &path[3 * (k - 1)];
        const double* b = &path[3 * k];
        cum[k] = cum[k - 1] + std::sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) +
                                        (b[2] - a[2]) * (b[2] - a[2]));
    }
}

double gap_at(const FollowConfig& cfg, const double* T, const double* p) {
    double x[3];
    const double dx = p[0] - T[3], dy = p[1] - T[7], dz = p[2] - T[11];
    for (int j = 0; j < 3; ++j) x[j] = dx * T[j] + dy * T[4 + j] + dz * T[8 + j];
    if (cfg.gap == snakeik::FollowGap::Chord) return std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) - cfg.gap_radius;
    return std::hypot(std::hypot(x[0], x[1]) - cfg.gap_a1, x[2]) - cfg.gap_a2;
}

// Distance from p to the polyline.
double path_distance(const std::vector<double>& path, const double* p) {
    double best = 1e300;
    for (std::size_t k = 0; k + 1 < path.size() / 3; ++k) {
        const double* a = &path[3 * k];
        const double* b = &path[3 * k + 3];
        double ab[3], ap[3], l2 = 0, t = 0;
        for (int r = 0; r < 3; ++r) {
            ab[r] = b[r] - a[r];
            ap[r] = p[r] - a[r];
            l2 += ab[r] * ab[r];
            t += ap[r] * ab[r];
        }
        t = std::min(std::max(t / l2, 0.0), 1.0);
        double d2 = 0;
        for (int r = 0; r < 3; ++r) d2 += (ap[r] - t * ab[r]) * (ap[r] - t * ab[r]);
        best = std::min(best, std::sqrt(d2));
    }
    return best;
}

void follows(int lead_modules) {
    FollowConfig cfg;
    cfg.snake = snake(kModules);
    cfg.lead_modules = lead_modules;
    cfg.module_length = kL;
    bent_path(cfg.path, cfg.cum);
    const Chain lead_chain = snake(lead_modules);
    snakeik::ShortModel sm;
    snakeik::LongModel lm;
    std::vector<FollowLead> leads;
    if (lead_modules == 1) {
        cfg.gap = snakeik::FollowGap::Surface;
        cfg.gap_a1 = 11.0;
        cfg.gap_a2 = 53.12;
    } else {
        cfg.gap = snakeik::FollowGap::Chord;
        cfg.gap_radius = 0.95 * lead_modules * kL;
    }
    if (lead_modules <= 2) {
        CHECK(snakeik::make_short_model(lead_chain, sm));
        leads.emplace_back(cfg, sm, snakeik::make_short_limits(lead_chain, sm), snakeik::FollowSolver::ShortClosest);
    } else {
        CHECK(snakeik::make_long_model(lead_chain, lm));
        leads.emplace_back(cfg, lm);
    }
    FollowLead& f = leads.front();
    const int n = f.n(), lpm = cfg.links_per_module;
    std::vector<double> q(static_cast<std::size_t>(n), 0.0), prev(q);
    double s = -kModules * kL, u = 0.0;
    std::vector<double> frames_prev(16 * static_cast<std::size_t>(n + 1)), frames(frames_prev);
    Chain at0 = cfg.snake;
    int steps = 0, exact = 0;
    double worst_tip = 0, worst_gap = 0, worst_path = 0, worst_frame = 0;
    for (;;) {
        prev = q;
        const double s_prev = s;
        const snakeik::FollowAnswer a = f.step(s, q.data(), u);
        if (!a.via.found) {
            CHECK(s == s_prev);
            CHECK(q == prev);
            break;
        }
        ++steps;
        CHECK(a.status == snakeik::Status::Reached);
        CHECK(a.via.arc_mm > u);
        u = a.via.arc_mm;
        // the tip on the via-point, the via-point on the path and on the lead's set
        double T_lead[16], tip[16];
        f.lead_frame(s, q.data(), T_lead);
        snakeik::fk_frame(at0, q.data(), static_cast<std::size_t>(n), s, tip);
        const double e = std::hypot(std::hypot(tip[3] - a.via.point[0], tip[7] - a.via.point[1]), tip[11] - a.via.point[2]);
        worst_tip = std::max(worst_tip, e);
        CHECK(std::fabs(e - a.error_mm) < 1e-9);
        worst_gap = std::max(worst_gap, std::fabs(gap_at(cfg, T_lead, a.via.point)));
        worst_path = std::max(worst_path, path_distance(cfg.path, a.via.point));
        // boundaries: module j now where module j + lead_modules was one step earlier (straight modules fed)
        bool straight = true;
        for (int i = 0; i < lead_modules * lpm; ++i) straight = straight && prev[static_cast<std::size_t>(i)] == 0.0;
        if (straight) {
            ++exact;
            for (int j = 0; j + lead_modules <= kModules; ++j) {
                double now[16], before[16];
                snakeik::fk_frame(at0, q.data(), static_cast<std::size_t>(lpm * j), s, now);
                snakeik::fk_frame(at0, prev.data(), static_cast<std::size_t>(lpm * (j + lead_modules)), s_prev, before);
                for (int k = 0; k < 12; ++k) worst_frame = std::max(worst_frame, std::fabs(now[k] - before[k]));
            }
        }
        CHECK(steps < 1000);
        if (steps >= 1000) break;
    }
    std::printf("lead %d module(s): %d steps (%d exact transitions), tip %.3g mm, gap %.3g mm, path %.3g mm, "
                "frames %.3g\n", lead_modules, steps, exact, worst_tip, worst_gap, worst_path, worst_frame);
    CHECK(exact >= kModules / lead_modules);
    CHECK(worst_tip < 1e-6);
    CHECK(worst_gap < 1e-9);
    CHECK(worst_path < 1e-9);
    CHECK(worst_frame < 1e-9);
}

}  // namespace

int main() {
    for (int k : {1, 2, 3}) follows(k);
    return snakeik_test::report("test_follow");
}
