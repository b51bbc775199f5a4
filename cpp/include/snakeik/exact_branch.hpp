// The branch geometry of the 4-link (and 2-link) exact solver, written once for one target
// (docs/exact_solver.md, eqs. 2-9).  Python's snakeik.ik.exact.branch and batch, one to one.
//
// For a fixed theta1 the target seen from the tip O1 of link 1, in frame 1, is
// q = (rho1 - a1, e1 z, -e1 sigma1) (eq. 2); with u = a3 + a4 cos(theta4) and
// K = |q|^2 - a2^2 - a4^2 + a3^2
//
//     f(u) = L u^2 + 4 a3 K u - (K^2 + 4 a2^2 q_z^2) = 0,   L = 4 (a2^2 - a3^2)     (eq. 4)
//
// gives up to two roots u; each gives theta3 by atan2 and two signs of sin(theta4), and theta2
// follows by atan2 (eq. 5): up to four branches per theta1, labelled j = 2 * root + (sin theta4 < 0).
//
// Every function is pure: no allocation, no exception, no global state.  Angles are DH angles
// (theta = q + offset) unless a name says "joint".  Lengths mm, angles rad.  The 2n-link solver
// calls these for its last four links with a ShortModel of those links.
#pragma once

#include "snakeik/exact_short.hpp"

namespace snakeik {
namespace exact {

inline constexpr double kPi = 3.141592653589793;
inline constexpr double kTwoPi = 6.283185307179586;
// EXACT_CANDIDATE_MM: a candidate whose error measure is at most this (mm) counts as exact.
inline constexpr double kExactCandidateMm = 1e-9;
// U_FREE_MM: |u| (mm) below which theta3 is free (tip on joint 3's axis): theta3 of the reference is used.
inline constexpr double kUFreeMm = 1e-10;
// FAR_REACHES: targets farther than this many reaches (max(scale, 1 mm)) get the straight pose aimed at them.
inline constexpr double kFarReaches = 1e6;

struct Vec3 {
    double x = 0, y = 0, z = 0;
};

// `a` wrapped into [-pi, pi): a - 2 pi floor((a + pi) / (2 pi)) (snakeik.model.angles.wrap_angle).
double wrap_angle(double a) noexcept;

// Joint angles (rad, wrapped into [-pi, pi)) of DH angles `theta` (m.n values): full-turn ranges.
void to_joint(const ShortModel& m, const double* theta, double* q) noexcept;

// ----------------------------------------------------------------------------- quadratics
// The roots of a x^2 + b x + c in the cancellation-free form: s = -(b + sign(b) sqrt(max(disc, 0))) / 2,
// r1 = s / a, r2 = c / s (r2 = r1 where disc <= 0 or s = 0).  For disc < 0 both are the real part.
// `a` must be nonzero.  The one quadratic-roots routine: eq. 4 and the feasible-set quadratics use it.
struct Quadratic {
    double r1 = 0, r2 = 0;
    double disc = 0;  // b^2 - 4 a c
};
Quadratic quadratic_roots(double a, double b, double c) noexcept;

// Real roots of a c^2 + b c + c0 with degree drops (batch.quad_roots_in): the coefficients are scaled
// by their largest magnitude; |a| <= 1e-13 is linear, |b| <= 1e-13 too is no root; a double root shows
// up with a tiny negative discriminant (>= -1e-12) and is kept.  count = 0, 1 (r2 = r1) or 2.
struct RealRoots {
    double r1 = 0, r2 = 0;
    int count = 0;
};
RealRoots real_roots(double a, double b, double c) noexcept;

// ----------------------------------------------------------------------------- one theta1 (eqs. 2-5)
// Target relative to O1 in frame 1 for the DH angle t1 (eq. 2), mm.
Vec3 frame1(const ShortModel& m, double t1, double x, double y, double z) noexcept;

// The two roots of f(u) (eq. 4) from K (mm^2) and h = q_z (mm); u2 = u1 where they do not split; for
// complex roots both are the real part and `miss` (mm) is the gap | |(u c3, u s3)| - |u| |, else 0.
struct URoots {
    double u1 = 0, u2 = 0, miss = 0;
};
URoots u_roots(const ShortModel& m, double K, double h) noexcept;

// Everything the four branches at t1 share (eqs. 2, 4).
struct Roots {
    double qx = 0, qy = 0, qz = 0;  // frame-1 target, mm
    double K = 0;                   // |q|^2 - a2^2 - a4^2 + a3^2, mm^2
    double at_q = 0;                // atan2(q_y, q_x), rad
    double u1 = 0, u2 = 0, miss = 0;
};
Roots roots(const ShortModel& m, double x, double y, double z, double t1) noexcept;

// How far (mm) a branch with root u is from feasible: u outside [umin, umax] plus `miss`.
double violation(const ShortModel& m, double u, double miss) noexcept;

// What both branches of root u share (eqs. 3, 5): cos(theta4), |sin(theta4)|, u cos(theta3) and
// a2 + u cos(theta3) (mm).
struct RootTerms {
    double c4 = 0, s4 = 0, uc3 = 0, wx = 0;
};
RootTerms root_terms(const ShortModel& m, double K, double u) noexcept;

// DH theta3 of root u (eq. 3); `t3_ref` (DH, rad) where theta3 is free (|u| <= kUFreeMm), nullptr: atan2's.
double theta3(const ShortModel& m, double qz, double u, double uc3, const double* t3_ref) noexcept;

// DH theta2 of the branch with signed sin(theta4) = s4 (eq. 5).
double theta2(const ShortModel& m, double at_q, double s4, double wx) noexcept;

// The four branches at t1 (batch.branches4): theta[j] = DH (t1, t2, t3, t4), viol[j] mm.
struct Branches4 {
    double theta[4][4] = {};
    double viol[4] = {};
};
void branches4(const ShortModel& m, double t1, double x, double y, double z, const double* t3_ref,
               Branches4& out) noexcept;

// Branch j at t1 with the terms its derivative needs (batch.branch_state; by_size: roots ordered by u,
// the larger first, as batch.branches4_sorted labels them).
struct BranchState {
    double qx = 0, qy = 0, qz = 0, K = 0, u = 0, viol = 0, c4 = 0, s4 = 0, uc3 = 0;
    double theta[4] = {};  // DH
};
BranchState branch_state(const ShortModel& m, double t1, double x, double y, double z, int j, bool by_size,
                         const double* t3_ref) noexcept;

// The Gauss-Newton step in theta1 (eq. 9) from a branch's terms and the wrapped joint differences d1..d4
// to the reference (branch.gn_step): step (rad, not clamped; 0 where undefined) and gain = |theta'|^2
// (inf where undefined: a fold, s4 = 0).
struct Step {
    double step = 0, gain = 0;
};
Step gn_step(const ShortModel& m, double qx, double qy, double qz, double K, double u, double c4, double s4,
             double uc3, double d1, double d2, double d3, double d4) noexcept;

// batch.gn_step: the step of branch j at t1 towards `shift` (the reference in DH angles, 4 values).
Step branch_gn_step(const ShortModel& m, double t1, double x, double y, double z, int j,
                    const double* shift) noexcept;

// ----------------------------------------------------------------------------- tips
// Closed-form tips from the cosines and sines of the DH angles (branch.tip4 / tip2), mm.
Vec3 tip4(const ShortModel& m, double c1, double s1, double c2, double s2, double c3, double s3, double c4,
          double s4) noexcept;
Vec3 tip2(const ShortModel& m, double c1, double s1, double c2, double s2) noexcept;
// Tip of DH angles theta (m.n values) (batch.fk_theta), mm.
Vec3 fk_theta(const ShortModel& m, const double* theta) noexcept;
// |fk_theta(theta) - (x, y, z)|, mm.
double fk_error(const ShortModel& m, const double* theta, double x, double y, double z) noexcept;

// ----------------------------------------------------------------------------- the feasible theta1 set (eqs. 6-7)
// K at c = 0 (eq. 6): |p|^2 + a1^2 - a2^2 - a4^2 + a3^2, mm^2 (P2 = |p|^2).
double k0(const ShortModel& m, double P2) noexcept;

// Coefficients of a quadratic in c = cos(theta1 - phi).
struct CQuad {
    double a = 0, b = 0, c = 0;
};
// g_u(c) = 0: a root of f equals u (eq. 7); r = hypot(x, y).
CQuad c_quadratic_at(const ShortModel& m, double r, double K0, double u) noexcept;
// The three quadratics whose roots bound the feasible set: u = umin, u = umax, D(c) / (16 a2^2).
void c_quadratics(const ShortModel& m, double r, double K0, CQuad out[3]) noexcept;

// Smallest violation (mm in u) over the roots of f at c = cos(theta1 - phi); 0: feasible.
double violation_at_c(const ShortModel& m, double c, double r, double K0) noexcept;

// Sorted candidate end points of the feasible set in c (batch.c_breakpoints): 8 values in [-1, 1],
// -1 and 1 included, absent roots repeat -1.
void c_breakpoints(const ShortModel& m, double r, double P2, double out[8]) noexcept;

// The 8 breakpoints, then the 7 segment midpoints, their violation measures and phi = atan2(y, x)
// (search._feasible_points).
struct FeasiblePoints {
    double c[15] = {};
    double viol[15] = {};
    double phi = 0;
};
void feasible_points(const ShortModel& m, double x, double y, double z, FeasiblePoints& out) noexcept;

// ----------------------------------------------------------------------------- 2 links and nearest points
// The 2-link solution at t1 (batch.branches2): DH theta (t1, t2) and the distance (mm) of the target to it.
void branches2(const ShortModel& m, double t1, double x, double y, double z, double theta[2],
               double& dist) noexcept;

// The closed-form nearest surface points of the 2-link module (batch.nearest2): theta1 = phi, phi + pi
// and t1_ref (DH), each with its distance (mm).
struct Nearest2 {
    double theta[3][2] = {};
    double dist[3] = {};
};
void nearest2(const ShortModel& m, double x, double y, double z, double t1_ref, Nearest2& out) noexcept;

// The nearest boundary configuration of an unreachable 4-link target in closed form (eq. 8',
// batch.nearest4_closed): DH angles and the torus distance (mm).  t1_ref (DH): the side and the free
// theta1 on the base axis.
struct Nearest4 {
    double theta[4] = {};
    double dist = 0;
};
Nearest4 nearest4_closed(const ShortModel& m, double x, double y, double z, double t1_ref) noexcept;

}  // namespace exact
}  // namespace snakeik
