#pragma once
// Pairwise cohesion/adhesion force for surface tension and wetting (Tartakovsky & Meakin 2005;
// Kordilla, Noffz & Tartakovsky 2016 eq. 3-4), in the general form of physics.md section 3:
//
//   F_ij = s_ij [ A w(r / (a1 h)) - B w(r / (a2 h)) + C w(r / (a3 h)) ] e_ij,   F_ij > 0 repulsive
//   w(x) = 1 - 6x^2 + 6x^3 (x < 1/2),  2 (1-x)^3 (1/2 <= x < 1),  0 beyond   (w(0) = 1)
//
// s_ij = s_ff between fluid particles, s_sf between fluid and wall; no solid-solid force. The
// kernel normalisation is absorbed in s. Readings (physics.md table):
//   literal          A = B = 1/8, a1 = 1, a2 = 2    (paper: A = (h1/h2)^3, h2 = 2 h1): range 2h,
//                    zero at r = 0, attractive everywhere           <- the default reading
//   repulsive_core   A = 2, a1 = 1/2, B = 1, a2 = 1: range h, repulsive core
//   attractive_only  A = 1, a1 = 1/2, B = 1, a2 = 1: range h
//   literal_core     A = 2, a1 = 1, B = 1/8, a2 = 2: the literal attraction at 2h plus a repulsive
//                    core of range h (physics.md's first candidate; holds drops and films at
//                    c0 = 1.5 m/s where the literal reading pairs: fracsph validate pair-force-map)
//   cosine           F = s cos(3 pi r / (2h)) for r < h (Tartakovsky & Meakin 2005)
// The third term (C = physics.pair_force_core, a3 = pair_force_core_over_h; C = 0, off, unless
// asked for) is a short repulsive core inside the nearest-neighbour shell (a3 h ~ 0.6 dx): it acts
// only on pairs closer than any a liquid keeps, so it does not cage the liquid as literal_core's
// core of range h does (physics.md s6, the shear wave), but it pushes apart a pair that a stiff
// EOS lets close (the Wendland gradient vanishes at r = 0, so pressure cannot: physics.md s3).
// The acceleration is the force over the *receiving* particle's mass (the paper prints 1/m_j):
//   a_i += F_ij / m_i,  a_j -= F_ij / m_j,  so momentum is conserved exactly for any masses.
//
// Cost: this pass has range 2h (about 460 neighbours at h = 2.4 dx, 1300 at 3.42) and dominates a
// cohesive step, so the evaluator divides once per pair (1/r): the lengths a1 h, a2 h enter as
// their inverses (with_scales()) and the masses as 1/m (the engine's, set at each list rebuild).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>

#include "fracsph/core/case.hpp"

namespace fracsph {

struct PairForceProfile {
  double a = 0.0, a1 = 1.0, b = 0.0, a2 = 1.0;  // F/s = a w(r/(a1 h)) - b w(r/(a2 h)) + c w(r/(a3 h))
  double c = 0.0, a3 = 0.175;                   // the short core: off while c = 0
  bool cosine = false;
  double h = 0.0;
  double inv_h1 = 0.0, inv_h2 = 0.0, inv_h3 = 0.0;  // 1 / (a1 h), 1 / (a2 h), 1 / (a3 h): with_scales()

  /// This profile with its inverse lengths set; named() and from() return it so. Call it again
  /// after changing h, a1, a2 or a3 by hand.
  PairForceProfile with_scales() const {
    PairForceProfile p = *this;
    p.inv_h1 = 1.0 / (a1 * h);
    p.inv_h2 = 1.0 / (a2 * h);
    p.inv_h3 = 1.0 / (a3 * h);
    return p;
  }

  static PairForceProfile named(const std::string& name, double h) {
    PairForceProfile p;
    p.h = h;
    if (name == "literal") {
      p.a = 0.125;
      p.a1 = 1.0;
      p.b = 0.125;
      p.a2 = 2.0;
    } else if (name == "literal_core") {
      p.a = 2.0;
      p.a1 = 1.0;
      p.b = 0.125;
      p.a2 = 2.0;
    } else if (name == "repulsive_core") {
      p.a = 2.0;
      p.a1 = 0.5;
      p.b = 1.0;
      p.a2 = 1.0;
    } else if (name == "attractive_only") {
      p.a = 1.0;
      p.a1 = 0.5;
      p.b = 1.0;
      p.a2 = 1.0;
    } else if (name == "cosine") {
      p.cosine = true;
    } else
      throw std::invalid_argument("unknown pair-force profile '" + name + "'");
    return p.with_scales();
  }

  /// The profile a case asks for: physics.pair_force, then its A, B, h1/h, h2/h overrides and
  /// its short core (C, a3).
  static PairForceProfile from(const PhysicsParams& ph) {
    PairForceProfile p = named(ph.pair_force, ph.h());
    if (ph.pair_force_A) p.a = *ph.pair_force_A;
    if (ph.pair_force_B) p.b = *ph.pair_force_B;
    if (ph.pair_force_h1) p.a1 = *ph.pair_force_h1;
    if (ph.pair_force_h2) p.a2 = *ph.pair_force_h2;
    p.c = ph.pair_force_core;
    p.a3 = ph.pair_force_core_h;
    return p.with_scales();
  }

  /// Support of the force [m].
  double range() const { return cosine ? h : h * std::max({a1, a2, has_core() ? a3 : 0.0}); }
  /// Whether the third, short-range term is on (its evaluator is compiled apart: PairForceEvaluator).
  bool has_core() const { return !cosine && c > 0.0; }

  static double shape(double x) {
    // Both pieces, then selects instead of branches, so that the pair pass vectorises.
    const double y = 1.0 - x;
    const double inner = 1.0 - 6.0 * x * x + 6.0 * x * x * x;
    const double outer = 2.0 * y * y * y;
    const double w = x < 0.5 ? inner : outer;
    return x < 1.0 ? w : 0.0;
  }

  /// F / s of the two-Wendland profiles (everything but "cosine"), without the short core.
  double polynomial_value(double r) const { return a * shape(r * inv_h1) - b * shape(r * inv_h2); }
  /// F / s of the short core alone.
  double core_value(double r) const { return c * shape(r * inv_h3); }
  /// F / s of the Tartakovsky-Meakin cosine.
  double cosine_value(double r) const { return r < h ? std::cos(1.5 * 3.14159265358979323846 * r / h) : 0.0; }
  /// F / s at distance r (positive: repulsive).
  double value(double r) const {
    return cosine ? cosine_value(r) : polynomial_value(r) + (has_core() ? core_value(r) : 0.0);
  }
};

/// Evaluator for pair_pass (D = 3): writes a_i and a_j contributions of F_ij. kCosine picks the
/// profile at compile time: a call to cos in the loop (even one not taken) keeps the compiler
/// from vectorising it, so the polynomial profiles get a loop of their own (for_pair_force).
/// kOneMass: every source and target has the same mass, 1/m = `inv_m`, so a_j = -a_i: no gather
/// of 1/m_j and half the products (the fluid-fluid pass of a scene filled at one spacing). The
/// same formula as the general evaluator ((-f) c = -(f c) in IEEE arithmetic), but not always the
/// same bits: GCC may contract the profile's multiply-adds into FMAs differently in the two loops
/// (seen on an AVX2 + FMA machine; the engine therefore picks one evaluator for all ranks).
/// kTargetStrength: each target has its own s (s_j[j]: a wall's own s_sf, a coating) in place of s.
/// kCore: the profile's short core is on (a third spline, left out of the loop when it is off).
template <bool kCosine, bool kOneMass = false, bool kTargetStrength = false, bool kCore = false>
struct PairForceEvaluator {
  PairForceProfile profile;
  double s = 0.0;
  const double* inv_m_i;  // 1 / mass of the sources and of the targets (unused with kOneMass)
  const double* inv_m_j;
  double inv_m = 0.0;           // kOneMass: the one 1 / mass
  const double* s_j = nullptr;  // kTargetStrength: the targets' own s [N]

  void operator()(std::uint32_t i, std::uint32_t j, double rx, double ry, double rz, double r, double* out_i,
                  double* out_j) const {
    double v = kCosine ? profile.cosine_value(r) : profile.polynomial_value(r);
    if constexpr (kCore) v += profile.core_value(r);
    const double inv_r = r > 0.0 ? 1.0 / r : 0.0;  // coincident particles: no direction, no force
    const double s_ij = kTargetStrength ? s_j[j] : s;
    const double f = s_ij * v * inv_r;  // F_ij / r: times r_ij gives F e_ij
    const double fx = f * rx, fy = f * ry, fz = f * rz;
    if constexpr (kOneMass) {
      out_i[0] = fx * inv_m;
      out_i[1] = fy * inv_m;
      out_i[2] = fz * inv_m;
      out_j[0] = -out_i[0];
      out_j[1] = -out_i[1];
      out_j[2] = -out_i[2];
    } else {
      const double inv_mi = inv_m_i[i], inv_mj = inv_m_j[j];
      out_i[0] = fx * inv_mi;
      out_i[1] = fy * inv_mi;
      out_i[2] = fz * inv_mi;
      out_j[0] = -fx * inv_mj;
      out_j[1] = -fy * inv_mj;
      out_j[2] = -fz * inv_mj;
    }
  }
};

/// for_pair_force's dispatch over the evaluator kinds, with the short core on (kCore) or off.
template <bool kCore, class Fn>
void for_pair_force_kind(const PairForceProfile& profile, double s, const double* inv_m_i, const double* inv_m_j,
                         Fn&& fn, double one_inv_mass, const double* target_s) {
  if (target_s != nullptr) {
    if (profile.cosine)
      fn(PairForceEvaluator<true, false, true>{profile, s, inv_m_i, inv_m_j, 0.0, target_s});
    else
      fn(PairForceEvaluator<false, false, true, kCore>{profile, s, inv_m_i, inv_m_j, 0.0, target_s});
  } else if (one_inv_mass > 0.0) {
    if (profile.cosine)
      fn(PairForceEvaluator<true, true>{profile, s, inv_m_i, inv_m_j, one_inv_mass});
    else
      fn(PairForceEvaluator<false, true, false, kCore>{profile, s, inv_m_i, inv_m_j, one_inv_mass});
  } else if (profile.cosine) {
    fn(PairForceEvaluator<true>{profile, s, inv_m_i, inv_m_j});
  } else {
    fn(PairForceEvaluator<false, false, false, kCore>{profile, s, inv_m_i, inv_m_j});
  }
}

/// Calls fn(evaluator) with the evaluator of `profile`'s kind, for s, 1/m of sources and targets.
/// `one_inv_mass` > 0 says every source and target has that 1/m (the kOneMass evaluator);
/// `target_s`, if not null, gives each target its own s (the kTargetStrength evaluator).
template <class Fn>
void for_pair_force(const PairForceProfile& profile, double s, const double* inv_m_i, const double* inv_m_j, Fn&& fn,
                    double one_inv_mass = 0.0, const double* target_s = nullptr) {
  if (profile.has_core())
    for_pair_force_kind<true>(profile, s, inv_m_i, inv_m_j, std::forward<Fn>(fn), one_inv_mass, target_s);
  else
    for_pair_force_kind<false>(profile, s, inv_m_i, inv_m_j, std::forward<Fn>(fn), one_inv_mass, target_s);
}

}  // namespace fracsph
