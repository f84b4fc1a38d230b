#include "fracsph/engine/boundaries.hpp"

#include <cmath>
#include <memory>

#include "fracsph/physics/bounce_back_holmes.hpp"

namespace fracsph {

BounceBack::Result BounceBack::apply() {
  const auto& ph = s_.physics();
  Result result;
  if (!ph.bounce_back) return result;  // (a rank without wall pairs still joins the reductions below)
  ScopedTimer timer(s_.times.walls);
  ParticleStore& fluid = s_.fluid;
  const ParticleStore& active = s_.active;
  const double n0 = s_.lattice_n0;
  std::vector<double> ns, gx, gy, gz;
  sph_.wall_proximity(ns, gx, gy, gz);
  const WallProximity proximity{s_.kernel, active.m.data(), 1.0 / ph.wall_rho0()};  // the n^s formula
  const std::size_t nf = fluid.n_owned();
  std::int64_t moved = 0;
  double max_disp2 = 0.0;
  std::unique_ptr<GuardReport> inside;
  std::size_t inside_index = 0;
  for (std::size_t i = 0; i < nf && !inside; ++i) {
    const double phi = ns[i] / n0;
    if (!(phi > 0.5)) continue;
    const double g = std::sqrt(gx[i] * gx[i] + gy[i] * gy[i] + gz[i] * gz[i]);
    if (!(g > 0.0)) continue;
    // Outward normal n = -grad c / |grad c|; dd = beta dx (phi_s / 0.5 - 1).
    const double nx = -gx[i] / g, ny = -gy[i] / g, nz = -gz[i] / g;
    const double dd = ph.bounce_back_beta * ph.dx * (phi / 0.5 - 1.0);
    fluid.x[i] += dd * nx;
    fluid.y[i] += dd * ny;
    fluid.z[i] += dd * nz;
    // No velocity into the wall: drop the inward normal component (of v and of v_est).
    auto drop_inward = [&](double& ux, double& uy, double& uz) {
      const double un = ux * nx + uy * ny + uz * nz;
      if (un < 0.0) {
        ux -= un * nx;
        uy -= un * ny;
        uz -= un * nz;
      }
    };
    if (!ph.bounce_back_keep_velocity) {
      drop_inward(fluid.vx[i], fluid.vy[i], fluid.vz[i]);
      drop_inward(fluid.vex[i], fluid.vey[i], fluid.vez[i]);
    }
    const double dx = fluid.x[i] - lists_.x_at_build[i], dy = fluid.y[i] - lists_.y_at_build[i],
                 dz = fluid.z[i] - lists_.z_at_build[i];
    max_disp2 = std::max(max_disp2, dx * dx + dy * dy + dz * dz);
    ++moved;
    // Still deeper than 0.5 dx behind the wall surface after the move: the bounce-back could not
    // get it out (an impact far faster than the time step allows). Stop instead of going on with
    // fluid inside the wall.
    double ns_after = 0.0;
    for (std::uint32_t k = lists_.fw.offset[i]; k < lists_.fw.offset[i + 1]; ++k) {
      const std::uint32_t j = lists_.fw.index[k];
      const double rx = fluid.x[i] - active.x[j], ry = fluid.y[i] - active.y[j], rz = fluid.z[i] - active.z[j];
      const double r = std::sqrt(rx * rx + ry * ry + rz * rz);
      double out_i[4], out_j[4];
      if (r < s_.kernel.h) {
        proximity(static_cast<std::uint32_t>(i), j, rx, ry, rz, r, out_i, out_j);
        ns_after += out_i[0];
      }
    }
    const double phi_after = ns_after / n0;
    if (phi_after > s_.phi_inside) {
      inside = std::make_unique<GuardReport>(
          GuardReport{"inside-wall", s_.rank(), s_.step, s_.time, fluid.id[i], "solid_fraction", phi_after,
                      "solid fraction " + fmt("%.3f", phi_after) + " after the bounce-back (" + fmt("%.3f", phi) +
                          " before; " + fmt("%.3f", s_.phi_inside) + " is 0.5 dx behind a flat wall surface)"});
      inside_index = i;
    }
  }
  guards_.stop_if_any(inside.get(), inside_index);
  result.moved = s_.comm->sum(moved);
  count_ += result.moved;
  if (result.moved > 0) result.beyond_skin = s_.comm->max(max_disp2) > 0.25 * s_.skin * s_.skin;
  return result;
}

bool OutflowFaces::remove_beyond() {
  const auto& d = s_.domain();
  ParticleStore& fluid = s_.fluid;
  const std::size_t nf = fluid.n_owned();
  const std::vector<double>* coord[3] = {&fluid.x, &fluid.y, &fluid.z};
  std::vector<char> leaving(nf, 0);
  std::vector<double> here(12, 0.0);  // per face: particles, then mass
  for (std::size_t i = 0; i < nf; ++i) {
    for (int a = 0; a < 3; ++a) {
      const double c = (*coord[a])[i];
      const int face = d.outflow_lower[a] && c < d.lower[a]    ? 2 * a
                       : d.outflow_upper[a] && c >= d.upper[a] ? 2 * a + 1
                                                               : -1;
      if (face < 0) continue;
      leaving[i] = 1;
      here[face] += 1.0;
      here[6 + face] += fluid.m[i];
      break;  // a particle beyond two faces (a corner) is counted at the first
    }
  }
  s_.comm->sum_in_place(here);
  if (here[0] + here[1] + here[2] + here[3] + here[4] + here[5] == 0.0) return false;
  fluid.remove_if(leaving);
  for (int f = 0; f < 6; ++f) {
    totals_.particles[f] += static_cast<std::int64_t>(here[f]);
    totals_.mass[f] += here[6 + f];
  }
  return true;
}

void OutflowFaces::restore(const std::vector<std::int64_t>& particles, const std::vector<double>& mass) {
  if (particles.size() != 6 || mass.size() != 6) return;
  for (int f = 0; f < 6; ++f) totals_.particles[f] = particles[f], totals_.mass[f] = mass[f];
}

std::vector<std::pair<std::string, double>> OutflowFaces::frame_attributes() const {
  // The digital scale: what has left through the outflow faces by this frame.
  std::vector<std::pair<std::string, double>> a;
  const auto& d = s_.domain();
  if (!d.has_outflow()) return a;
  a.emplace_back("outflow_particles", static_cast<double>(totals_.total_particles()));
  a.emplace_back("outflow_mass_kg", totals_.total_mass());
  for (int f = 0; f < 6; ++f) {
    const bool open = f % 2 == 0 ? d.outflow_lower[f / 2] : d.outflow_upper[f / 2];
    if (open) a.emplace_back(std::string("outflow_mass_kg_") + OutflowTotals::kFaceNames[f], totals_.mass[f]);
  }
  return a;
}

}  // namespace fracsph
