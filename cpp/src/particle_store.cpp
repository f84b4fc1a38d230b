#include "fracsph/particles/particle_store.hpp"

#include <cstring>
#include <stdexcept>

namespace fracsph {

using PS = ParticleStore;

const std::vector<PS::RealField>& PS::real_fields() {
  // name, components, arrays, flags. Acceleration is recomputed from positions and velocities
  // but is part of the integrator state (v(t+dt/2) needs a(t)), so it is checkpointed.
  static const std::vector<RealField> fields = {
      {"position", 3, {&PS::x, &PS::y, &PS::z}, kForwardKinematics | kOutput | kCheckpoint},
      {"velocity", 3, {&PS::vx, &PS::vy, &PS::vz}, kForwardKinematics | kOutput | kCheckpoint},
      {"velocity_extrapolated", 3, {&PS::vex, &PS::vey, &PS::vez}, kForwardKinematics | kCheckpoint},
      {"acceleration", 3, {&PS::ax, &PS::ay, &PS::az}, kCheckpoint},
      {"density", 1, {&PS::rho, nullptr, nullptr}, kForwardDensity | kOutput | kCheckpoint},
      {"pressure", 1, {&PS::p, nullptr, nullptr}, kForwardDensity | kOutput | kCheckpoint},
      {"inv_rho", 1, {&PS::inv_rho, nullptr, nullptr}, kForwardDensity},
      {"p_over_rho2", 1, {&PS::p_over_rho2, nullptr, nullptr}, kForwardDensity},
      {"mass", 1, {&PS::m, nullptr, nullptr}, kOutput | kCheckpoint},
      {"normal", 3, {&PS::nx, &PS::ny, &PS::nz}, kCheckpoint},
      {"depth", 1, {&PS::depth, nullptr, nullptr}, kCheckpoint},
      // A wall's own adhesion (a coating: the lab's hydrophobic grill beside the PMMA blocks).
      {"s_sf", 1, {&PS::s_sf, nullptr, nullptr}, kCheckpoint | kWallOutput},
  };
  return fields;
}

std::size_t PS::packed_size() {
  static const std::size_t n = [] {
    std::size_t k = 2;  // id, kind
    for (const auto& f : real_fields()) k += static_cast<std::size_t>(f.components);
    return k;
  }();
  return n;
}

void PS::pack(std::size_t i, const ImageMap& image, std::vector<double>& out) const {
  for (const auto& f : real_fields())
    for (int c = 0; c < f.components; ++c) {
      const double v = (this->*f.comp[c])[i];
      out.push_back(f.mapped(image, c, v));
    }
  double idbits;
  static_assert(sizeof(double) == sizeof(std::uint64_t), "ids travel as the bits of a double");
  std::memcpy(&idbits, &id[i], sizeof idbits);
  out.push_back(idbits);
  out.push_back(static_cast<double>(kind[i]));
}

void PS::append_packed(const double* record, bool as_ghost) {
  if (!as_ghost && n_ghost() != 0) throw std::logic_error("ParticleStore::append_packed (owned) with ghosts present");
  const std::size_t i = size();
  resize(i + 1);
  std::size_t k = 0;
  for (const auto& f : real_fields())
    for (int c = 0; c < f.components; ++c) (this->*f.comp[c])[i] = record[k++];
  std::memcpy(&id[i], &record[k++], sizeof(std::uint64_t));
  kind[i] = static_cast<std::uint8_t>(record[k]);
  if (as_ghost) {
    ghost_source.push_back(kRemoteGhost);
    ghost_map.push_back(ImageMap{});
  } else {
    n_owned_ = i + 1;
  }
}

void PS::resize(std::size_t n) {
  for (const auto& f : real_fields())
    for (int c = 0; c < f.components; ++c) (this->*f.comp[c]).resize(n);
  id.resize(n);
  kind.resize(n);
}

void PS::add(const std::array<double, 3>& pos, const std::array<double, 3>& vel, double mass, double density,
             std::uint64_t pid, Kind k, const std::array<double, 3>& normal, double wall_depth, double wall_s_sf) {
  if (n_ghost() != 0) throw std::logic_error("ParticleStore::add with ghosts present");
  const std::size_t i = size();
  resize(i + 1);
  x[i] = pos[0];
  y[i] = pos[1];
  z[i] = pos[2];
  vx[i] = vex[i] = vel[0];
  vy[i] = vey[i] = vel[1];
  vz[i] = vez[i] = vel[2];
  ax[i] = ay[i] = az[i] = 0.0;
  rho[i] = density;
  p[i] = 0.0;
  m[i] = mass;
  nx[i] = normal[0];
  ny[i] = normal[1];
  nz[i] = normal[2];
  depth[i] = wall_depth;
  s_sf[i] = wall_s_sf;
  id[i] = pid;
  kind[i] = static_cast<std::uint8_t>(k);
  n_owned_ = i + 1;
}

void PS::clear_ghosts() {
  resize(n_owned_);
  ghost_source.clear();
  ghost_map.clear();
}

void PS::remove_if(const std::vector<char>& remove) {
  clear_ghosts();
  std::size_t out = 0;
  for (std::size_t i = 0; i < n_owned_; ++i) {
    if (remove[i]) continue;
    if (out != i) {
      for (const auto& f : real_fields())
        for (int c = 0; c < f.components; ++c) (this->*f.comp[c])[out] = (this->*f.comp[c])[i];
      id[out] = id[i];
      kind[out] = kind[i];
    }
    ++out;
  }
  n_owned_ = out;
  resize(out);
}

void PS::permute(const std::vector<std::uint32_t>& order) {
  clear_ghosts();
  if (order.size() != n_owned_) throw std::logic_error("ParticleStore::permute: wrong size");
  std::vector<double> tmp(n_owned_);
  for (const auto& f : real_fields()) {
    for (int c = 0; c < f.components; ++c) {
      auto& a = this->*f.comp[c];
      for (std::size_t i = 0; i < n_owned_; ++i) tmp[i] = a[order[i]];
      a.swap(tmp);
    }
  }
  std::vector<std::uint64_t> tid(n_owned_);
  for (std::size_t i = 0; i < n_owned_; ++i) tid[i] = id[order[i]];
  id.swap(tid);
  std::vector<std::uint8_t> tk(n_owned_);
  for (std::size_t i = 0; i < n_owned_; ++i) tk[i] = kind[order[i]];
  kind.swap(tk);
}

void PS::add_ghost(std::uint32_t source, const ImageMap& image) {
  const std::size_t g = size();
  resize(g + 1);
  for (const auto& f : real_fields())
    for (int c = 0; c < f.components; ++c) {
      const double v = (this->*f.comp[c])[source];
      (this->*f.comp[c])[g] = f.mapped(image, c, v);
    }
  id[g] = id[source];
  kind[g] = kind[source];
  // A ghost of a ghost (corner images) points at the original owner with the composed map.
  std::uint32_t owner = source;
  ImageMap total = image;
  if (source >= n_owned_) {
    const std::size_t s = source - n_owned_;
    owner = ghost_source[s];
    total = ghost_map[s].then(image);
  }
  ghost_source.push_back(owner);
  ghost_map.push_back(total);
}

void PS::update_force_factors(bool ghosts_too) {
  for (std::size_t i = 0; i < (ghosts_too ? size() : n_owned_); ++i) {
    inv_rho[i] = 1.0 / rho[i];
    p_over_rho2[i] = p[i] * inv_rho[i] * inv_rho[i];
  }
}

void PS::forward(unsigned flag) {
  // Field by field, so each inner loop is one array; the arithmetic is RealField::mapped's,
  // with its choice (position, other vector, scalar) made once per field.
  for (const auto& f : real_fields()) {
    if (!(f.flags & flag)) continue;
    const bool position = f.comp[0] == &PS::x, vector = f.components == 3;
    for (int c = 0; c < f.components; ++c) {
      auto& a = this->*f.comp[c];
      for (std::size_t g = 0; g < n_ghost(); ++g) {
        const std::size_t s = ghost_source[g];
        if (s == kRemoteGhost) continue;
        const ImageMap& im = ghost_map[g];
        a[n_owned_ + g] = position ? im.position(c, a[s]) : vector ? im.sign[c] * a[s] : a[s];
      }
    }
  }
}

std::size_t PS::forwarded_size(unsigned flag) {
  std::size_t k = 0;
  for (const auto& f : real_fields())
    if (f.flags & flag) k += static_cast<std::size_t>(f.components);
  return k;
}

void PS::pack_forwarded(std::size_t i, const ImageMap& image, unsigned flag, double* out) const {
  for (const auto& f : real_fields())
    if (f.flags & flag)
      for (int c = 0; c < f.components; ++c) *out++ = f.mapped(image, c, (this->*f.comp[c])[i]);
}

void PS::unpack_forwarded(std::size_t i, unsigned flag, const double* in) {
  for (const auto& f : real_fields())
    if (f.flags & flag)
      for (int c = 0; c < f.components; ++c) (this->*f.comp[c])[i] = *in++;
}

std::size_t PS::bytes() const {
  std::size_t b = 0;
  for (const auto& f : real_fields())
    for (int c = 0; c < f.components; ++c) b += (this->*f.comp[c]).capacity() * sizeof(double);
  b += id.capacity() * sizeof(std::uint64_t) + kind.capacity();
  b += ghost_source.capacity() * sizeof(std::uint32_t) + ghost_map.capacity() * sizeof(ImageMap);
  return b;
}

}  // namespace fracsph
