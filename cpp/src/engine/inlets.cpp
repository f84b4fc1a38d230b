#include "fracsph/engine/inlets.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

#include "fracsph/core/errors.hpp"

namespace fracsph {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// splitmix64 (Steele, Lea & Flood 2014): a counter-based generator, so a random number is a
/// function of (seed, stream, counter) alone, the same on every rank and after any restart.
std::uint64_t mix(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// Uniform in [0, 1) from (seed, stream, counter).
double uniform(std::uint64_t seed, std::uint64_t stream, std::uint64_t counter) {
  const std::uint64_t z = mix(mix(seed ^ mix(stream)) ^ counter);
  return static_cast<double>(z >> 11) * (1.0 / 9007199254740992.0);
}

/// Standard normal (Box-Muller) from (seed, stream, counter).
double normal(std::uint64_t seed, std::uint64_t stream, std::uint64_t counter) {
  const double u1 = 1.0 - uniform(seed, stream, 2 * counter), u2 = uniform(seed, stream, 2 * counter + 1);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

enum Stream : std::uint64_t { kRateNoise = 1, kJitter = 2, kArea = 3 };

using P3 = std::array<double, 3>;

P3 add(const P3& a, const P3& b, double s = 1.0) { return {a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]}; }
double dot(const P3& a, const P3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
P3 cross(const P3& a, const P3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

std::string name_of(std::size_t k) { return "inlets[" + std::to_string(k) + "]"; }

std::string text(const P3& p) {
  std::ostringstream o;
  o.precision(9);
  o << "[" << p[0] << ", " << p[1] << ", " << p[2] << "]";
  return o.str();
}

}  // namespace

void Inlets::setup() {
  params_ = s_.run_case.inlets;
  const auto& ph = s_.physics();
  const auto& d = s_.domain();
  const double dx = ph.dx;
  particle_mass_ = ph.rho0 * dx * dx * dx;  // as every fluid particle of a scene composed in Python
  const std::size_t n = params_.size();
  sites_.assign(n, {});
  e1_.assign(n, {0, 0, 0});
  e2_.assign(n, {0, 0, 0});
  speed_.assign(n, 0.0);
  state_.assign(n, InletState{});
  for (std::size_t k = 0; k < n; ++k) {
    const InletParams& in = params_[k];
    // An in-plane basis: e1 along the axis least aligned with the direction, made orthogonal.
    const P3& dir = in.direction;
    int a = 0;
    for (int c = 1; c < 3; ++c)
      if (std::abs(dir[c]) < std::abs(dir[a])) a = c;
    P3 axis{0, 0, 0};
    axis[a] = 1.0;
    P3 e1 = add(axis, dir, -dot(axis, dir));
    const double l1 = std::sqrt(dot(e1, e1));
    for (double& c : e1) c /= l1;
    e1_[k] = e1;
    e2_[k] = cross(dir, e1);
    double area = 0.0;
    if (in.kind == InletParams::Kind::tube) {
      const double reach = 0.5 * in.inner_diameter - 0.5 * dx;
      const int m = static_cast<int>(std::floor(reach / dx + 1e-9));
      for (int i = -m; i <= m; ++i)
        for (int j = -m; j <= m; ++j)
          if (std::hypot(i * dx, j * dx) <= reach * (1.0 + 1e-12) + 1e-12 * dx)
            sites_[k].push_back(add(add(in.center, e1, i * dx), e2_[k], j * dx));
      area = static_cast<double>(sites_[k].size()) * dx * dx;
    } else {
      const P3 c = cross(in.edge1, in.edge2);
      area = std::sqrt(dot(c, c));
      if (!(area > 0.0)) area = std::sqrt(dot(in.edge1, in.edge1)) * dx;  // a line source, one spacing wide
    }
    speed_[k] = in.speed ? *in.speed : in.flow_rate / area;
    // A tube's sites, or an area source's corners (its draws lie between them), must lie in the
    // domain and outside every wall.
    std::vector<P3> checked = sites_[k];
    if (in.kind == InletParams::Kind::area)
      for (double u : {-0.5, 0.5})
        for (double v : {-0.5, 0.5}) checked.push_back(add(add(in.center, in.edge1, u), in.edge2, v));
    for (const P3& p : checked) {
      for (int c = 0; c < 3; ++c) {
        const bool on_plane = (d.symmetry_lower[c] && p[c] < d.lower[c] + 1e-2 * dx) ||
                              (d.symmetry_upper[c] && p[c] > d.upper[c] - 1e-2 * dx);
        if (p[c] < d.lower[c] || p[c] >= d.upper[c] || on_plane) {
          std::ostringstream o;
          o << "inside the domain [" << d.lower[c] << ", " << d.upper[c] << ") on axis " << "xyz"[c]
            << (on_plane ? ", at least 0.01 dx from a mirror plane" : "");
          throw CaseError(name_of(k) + ".center", text(in.center), o.str(),
                          name_of(k) + ": emission site " + text(p) + " is outside the domain (" + o.str() + ")");
        }
      }
      // Behind a wall surface: solid fraction phi_s = sum_j W(r_j) / n_0 over the walls (and their
      // images) above 1/2, the value on a flat surface (physics.md s4).
      const ParticleStore& w = s_.walls;
      double ns = 0.0;
      for (std::size_t j = 0; j < w.size(); ++j) {
        const double rx = p[0] - w.x[j], ry = p[1] - w.y[j], rz = p[2] - w.z[j];
        const double r = std::sqrt(rx * rx + ry * ry + rz * rz);
        if (r < s_.kernel.h) ns += s_.kernel.w(r);
      }
      if (ns / s_.lattice_n0 > 0.5) {
        std::ostringstream o;
        o << name_of(k) << ": emission site " << text(p) << " is inside a wall (solid fraction " << ns / s_.lattice_n0
          << " > 0.5, the value on a wall surface): move the source out of the wall";
        throw CaseError(name_of(k) + ".center", text(in.center), "emission sites outside every wall", o.str());
      }
    }
  }
}

double Inlets::rate_factor(std::size_t k, double t) const {
  const InletParams& in = params_[k];
  if (!(in.rate_noise > 0.0)) return 1.0;
  // Piecewise-linear interpolation of independent N(0, 1) knots every rate_noise_time.
  const double x = t / in.rate_noise_time;
  const double k0 = std::floor(x);
  const auto i0 = static_cast<std::uint64_t>(std::max(k0, 0.0));
  const double g0 = normal(in.seed, kRateNoise, i0), g1 = normal(in.seed, kRateNoise, i0 + 1);
  const double g = g0 + (x - k0) * (g1 - g0);
  return std::max(0.0, 1.0 + in.rate_noise * g);
}

std::vector<std::array<double, 3>> Inlets::candidates(std::size_t k, std::int64_t wanted) const {
  const InletParams& in = params_[k];
  const InletState& st = state_[k];
  const double dx = s_.physics().dx;
  std::vector<P3> out;
  if (in.kind == InletParams::Kind::tube) {
    const auto n = static_cast<std::int64_t>(sites_[k].size());
    const double jitter = in.position_jitter_over_dx * dx;
    for (std::int64_t t = 0; t < n; ++t) {
      P3 p = sites_[k][static_cast<std::size_t>((st.next_site + t) % n)];
      if (jitter > 0.0) {
        const auto c = static_cast<std::uint64_t>(st.draws + t);
        p = add(p, e1_[k], jitter * (2.0 * uniform(in.seed, kJitter, 2 * c) - 1.0));
        p = add(p, e2_[k], jitter * (2.0 * uniform(in.seed, kJitter, 2 * c + 1) - 1.0));
      }
      out.push_back(p);
    }
  } else {
    // Four draws per particle due (at most 256 a step): a draw that lands on fluid is spent.
    const std::int64_t n = std::min<std::int64_t>(4 * wanted, 256);
    for (std::int64_t t = 0; t < n; ++t) {
      const auto c = static_cast<std::uint64_t>(st.draws + t);
      const double u = uniform(in.seed, kArea, 2 * c) - 0.5, v = uniform(in.seed, kArea, 2 * c + 1) - 0.5;
      out.push_back(add(add(in.center, in.edge1, u), in.edge2, v));
    }
  }
  return out;
}

double Inlets::nearest2(const std::array<double, 3>& p, double reach, bool walls) const {
  // The candidate and its images (periodic shifts, mirror reflections) within reach of a face:
  // owned particles near an image are the ones whose own images would be near the candidate.
  const auto& d = s_.domain();
  std::vector<P3> images{p};
  for (int a = 0; a < 3; ++a) {
    const std::size_t n = images.size();
    const double len = d.upper[a] - d.lower[a];
    for (std::size_t i = 0; i < n; ++i) {
      P3 q = images[i];
      if (p[a] - d.lower[a] < reach) {
        if (d.periodic[a])
          q[a] = images[i][a] + len, images.push_back(q);
        else if (d.symmetry_lower[a])
          q[a] = 2.0 * d.lower[a] - images[i][a], images.push_back(q);
      }
      q = images[i];
      if (d.upper[a] - p[a] < reach) {
        if (d.periodic[a])
          q[a] = images[i][a] - len, images.push_back(q);
        else if (d.symmetry_upper[a])
          q[a] = 2.0 * d.upper[a] - images[i][a], images.push_back(q);
      }
    }
  }
  double best = reach * reach;
  const ParticleStore& f = s_.fluid;
  for (const P3& q : images) {
    lists_.for_fluid_near(q, [&](std::uint32_t j) {
      if (j >= f.n_owned()) return;  // ghosts are other ranks' owned particles, or images of these
      const double rx = q[0] - f.x[j], ry = q[1] - f.y[j], rz = q[2] - f.z[j];
      best = std::min(best, rx * rx + ry * ry + rz * rz);
    });
    if (walls) {
      const ParticleStore& w = s_.walls;  // every rank holds every wall: no reduction needed
      lists_.for_walls_near(q, [&](std::uint32_t j) {
        if (j >= w.n_owned()) return;
        const double rx = q[0] - w.x[j], ry = q[1] - w.y[j], rz = q[2] - w.z[j];
        best = std::min(best, rx * rx + ry * ry + rz * rz);
      });
    }
  }
  return best;
}

bool Inlets::emit(double t_new) {
  if (params_.empty()) return false;
  ScopedTimer timer(s_.times.inlets);
  const double t_old = s_.time, dx = s_.physics().dx, m = particle_mass_;
  const double rho0 = s_.physics().rho0;
  // Every inlet's spacing check reads the store as it was before this emission (the lists of the
  // last build), and the particles let in by earlier inlets are checked by hand: the store is
  // changed only after the last inlet.
  std::vector<std::pair<P3, std::size_t>> entering;  // position, inlet
  for (std::size_t k = 0; k < params_.size(); ++k) {
    const InletParams& in = params_[k];
    InletState& st = state_[k];
    const double a = std::max(t_old, in.start), b = std::min(t_new, in.stop);
    if (b > a) st.due_mass += rho0 * in.flow_rate * (b - a) * rate_factor(k, 0.5 * (a + b));
    const double backlog = st.due_mass - static_cast<double>(st.emitted) * m;
    const auto wanted = static_cast<std::int64_t>(std::floor(backlog / m));
    if (wanted <= 0) continue;
    const std::vector<P3> cand = candidates(k, wanted);
    const double reach = in.min_spacing_over_dx * dx;
    const bool walls = in.kind == InletParams::Kind::area;
    std::vector<double> near(cand.size());
    for (std::size_t c = 0; c < cand.size(); ++c) near[c] = -nearest2(cand[c], reach, walls);
    s_.comm->max_in_place(near);  // -min over ranks: every rank takes the same decisions
    std::vector<P3> taken;
    std::int64_t used = 0;  // candidates looked at, in order
    for (std::size_t c = 0; c < cand.size() && static_cast<std::int64_t>(taken.size()) < wanted; ++c) {
      ++used;
      if (-near[c] < reach * reach) continue;  // fluid (or a wall) too close
      bool clear = true;                       // and the particles let in this step
      auto away = [&](const P3& q) {
        const double rx = cand[c][0] - q[0], ry = cand[c][1] - q[1], rz = cand[c][2] - q[2];
        return rx * rx + ry * ry + rz * rz >= reach * reach;
      };
      for (const P3& q : taken) clear = clear && away(q);
      for (const auto& e : entering) clear = clear && away(e.first);
      if (clear) taken.push_back(cand[c]);
    }
    if (in.kind == InletParams::Kind::tube) {
      const auto n = static_cast<std::int64_t>(sites_[k].size());
      st.next_site = (st.next_site + used) % n;
      st.draws += used;
    } else {
      st.draws += static_cast<std::int64_t>(cand.size());
    }
    if (static_cast<std::int64_t>(taken.size()) < wanted) ++st.blocked_steps;
    for (const P3& p : taken) entering.emplace_back(p, k);
    st.emitted += static_cast<std::int64_t>(taken.size());
  }
  if (entering.empty()) return false;
  ParticleStore& f = s_.fluid;
  f.clear_ghosts();  // owned particles are appended; the lists are rebuilt after the emission
  for (const auto& [p, k] : entering) {
    const std::uint64_t id = s_.next_id++;  // in inlet order, then emission order: on every rank alike
    if (decomposition_.partition().locate(p) != s_.rank()) continue;
    const InletParams& in = params_[k];
    const P3 v{speed_[k] * in.direction[0], speed_[k] * in.direction[1], speed_[k] * in.direction[2]};
    f.add(p, v, m, rho0, id, Kind::fluid);
    f.vex.back() = v[0], f.vey.back() = v[1], f.vez.back() = v[2];
    f.ax.back() = f.ay.back() = f.az.back() = 0.0;
  }
  return true;
}

void Inlets::drive() {
  if (params_.empty()) return;
  ScopedTimer timer(s_.times.inlets);
  ParticleStore& f = s_.fluid;
  const double dx = s_.physics().dx;
  for (std::size_t k = 0; k < params_.size(); ++k) {
    const InletParams& in = params_[k];
    if (in.kind != InletParams::Kind::tube || !(in.drive_length > 0.0)) continue;
    const P3& d = in.direction;
    const double r = 0.5 * in.inner_diameter, u = speed_[k];
    for (std::size_t i = 0; i < f.n_owned(); ++i) {
      const P3 rel{f.x[i] - in.center[0], f.y[i] - in.center[1], f.z[i] - in.center[2]};
      const double s = dot(rel, d);
      if (s < -0.5 * dx || s > in.drive_length) continue;
      const P3 across = add(rel, d, -s);
      if (dot(across, across) >= r * r) continue;
      f.vx[i] = u * d[0], f.vy[i] = u * d[1], f.vz[i] = u * d[2];
      f.ax[i] = f.ay[i] = f.az[i] = 0.0;
    }
  }
}

double Inlets::injected_mass() const {
  double total = 0.0;
  for (const auto& st : state_) total += static_cast<double>(st.emitted) * particle_mass_;
  return total;
}

double Inlets::backlog_mass() const {
  double total = 0.0;
  for (const auto& st : state_) total += st.due_mass - static_cast<double>(st.emitted) * particle_mass_;
  return total;
}

std::vector<double> Inlets::serialize() const {
  std::vector<double> v;
  for (const auto& st : state_)
    v.insert(v.end(), {st.due_mass, static_cast<double>(st.emitted), static_cast<double>(st.next_site),
                       static_cast<double>(st.draws), static_cast<double>(st.blocked_steps)});
  return v;
}

void Inlets::restore(const std::vector<double>& v) {
  if (v.size() != 5 * state_.size())
    throw CaseError("restart.inlets", std::to_string(v.size() / 5), std::to_string(state_.size()) + " inlets",
                    "the checkpoint's inlet state is for " + std::to_string(v.size() / 5) + " inlets, the case has " +
                        std::to_string(state_.size()));
  for (std::size_t k = 0; k < state_.size(); ++k) {
    const double* r = v.data() + 5 * k;
    state_[k] = {r[0], static_cast<std::int64_t>(r[1]), static_cast<std::int64_t>(r[2]),
                 static_cast<std::int64_t>(r[3]), static_cast<std::int64_t>(r[4])};
  }
}

std::vector<std::pair<std::string, double>> Inlets::frame_attributes() const {
  std::vector<std::pair<std::string, double>> a;
  if (params_.empty()) return a;
  double due = 0.0;
  for (const auto& st : state_) due += st.due_mass;
  a.emplace_back("inlet_injected_mass_kg", injected_mass());
  a.emplace_back("inlet_due_mass_kg", due);
  a.emplace_back("inlet_backlog_kg", backlog_mass());
  return a;
}

}  // namespace fracsph
