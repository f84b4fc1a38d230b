#include "fracsph/engine/guards.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "fracsph/io/frame_writer.hpp"

namespace fracsph {

void Guards::stop_if_any(const GuardReport* mine, std::size_t fluid_index) const {
  const Communicator& comm = *s_.comm;
  const int who = comm.first_rank_with(mine != nullptr);
  if (who < 0) return;
  // The report travels as JSON; its doubles as their bits, since JSON has no NaN or inf and a
  // guard's value is often one of them.
  auto bits = [](double v) {
    std::uint64_t b;
    std::memcpy(&b, &v, sizeof b);
    return b;
  };
  auto from_bits = [](std::uint64_t b) {
    double v;
    std::memcpy(&v, &b, sizeof v);
    return v;
  };
  std::string text;
  if (comm.rank() == who) {
    GuardReport report = *mine;
    if (fluid_index != kNoParticle) write_guard_dump_for(report, fluid_index);
    text = Json{{"kind", report.kind},
                {"rank", report.rank},
                {"step", report.step},
                {"time_bits", bits(report.time)},
                {"particle_id", report.particle_id},
                {"field", report.field},
                {"value_bits", bits(report.value)},
                {"detail", report.detail}}
               .dump();
  }
  comm.broadcast(text, who);
  const Json j = Json::parse(text);
  throw SimulationError(GuardReport{j["kind"], j["rank"], j["step"], from_bits(j["time_bits"]), j["particle_id"],
                                    j["field"], from_bits(j["value_bits"]), j["detail"]});
}

void Guards::write_guard_dump_for(GuardReport& report, std::size_t fluid_index) const {
  const ParticleStore &fluid = s_.fluid, &active = s_.active;
  // Centre: the particle's position, or where it was at the last list build if that is not finite.
  double c[3] = {fluid.x[fluid_index], fluid.y[fluid_index], fluid.z[fluid_index]};
  if (!(std::isfinite(c[0]) && std::isfinite(c[1]) && std::isfinite(c[2])))
    c[0] = lists_.x_at_build[fluid_index], c[1] = lists_.y_at_build[fluid_index], c[2] = lists_.z_at_build[fluid_index];
  const double reach2 = (s_.kernel.h + s_.skin) * (s_.kernel.h + s_.skin);
  auto near = [&](const ParticleStore& st, std::vector<std::size_t>& rows) {
    for (std::size_t k = 0; k < st.size(); ++k) {
      const double dx = st.x[k] - c[0], dy = st.y[k] - c[1], dz = st.z[k] - c[2];
      if (dx * dx + dy * dy + dz * dz <= reach2 || (&st == &fluid && k == fluid_index)) rows.push_back(k);
    }
  };
  std::vector<std::size_t> fluid_rows, wall_rows;
  near(fluid, fluid_rows);
  near(active, wall_rows);
  const auto& o = s_.run_case.output;
  const std::string dir = !o.dump_directory.empty() ? o.dump_directory
                          : !o.directory.empty()    ? o.directory
                                                    : std::string(".");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  const std::string path = dir + "/fracsph-guard-rank" + std::to_string(report.rank) + "-step" +
                           std::to_string(report.step) + "-id" + std::to_string(report.particle_id) + ".h5";
  try {
    write_guard_dump(path, fluid, fluid_rows, active, wall_rows, report, s_.run_case.source.dump());
    report.detail += std::string(report.detail.empty() ? "" : "; ") + "dump " + path + " (" +
                     std::to_string(fluid_rows.size()) + " fluid, " + std::to_string(wall_rows.size()) +
                     " wall particles)";
  } catch (const std::exception& e) {
    report.detail += std::string(report.detail.empty() ? "" : "; ") + "no dump: " + e.what();
  }
}

void Guards::raise_if_any(const CaseError* error) const {
  const Communicator& comm = *s_.comm;
  const int who = comm.first_rank_with(error != nullptr);
  if (who < 0) return;
  std::string text;
  if (comm.rank() == who)
    text =
        Json{
            {"key", error->key()}, {"value", error->value()}, {"allowed", error->allowed()}, {"message", error->what()}}
            .dump();
  comm.broadcast(text, who);
  const Json j = Json::parse(text);
  throw CaseError(j["key"].get<std::string>(), j["value"].get<std::string>(), j["allowed"].get<std::string>(),
                  j["message"].get<std::string>());
}

void Guards::check_state() const {
  std::size_t index = 0;
  const std::unique_ptr<GuardReport> bad = first_bad_state(index);
  stop_if_any(bad.get(), index);
}

std::unique_ptr<GuardReport> Guards::first_bad_state(std::size_t& index) const {
  const ParticleStore& fluid = s_.fluid;
  const std::size_t nf = fluid.n_owned();
  const auto& d = s_.domain();
  struct FieldRef {
    const char* name;
    const std::vector<double>* v;
  };
  const FieldRef fields[] = {{"position.x", &fluid.x},      {"position.y", &fluid.y},     {"position.z", &fluid.z},
                             {"velocity.x", &fluid.vx},     {"velocity.y", &fluid.vy},    {"velocity.z", &fluid.vz},
                             {"density", &fluid.rho},       {"pressure", &fluid.p},       {"acceleration.x", &fluid.ax},
                             {"acceleration.y", &fluid.ay}, {"acceleration.z", &fluid.az}};
  for (const auto& f : fields) {
    const auto& v = *f.v;
    for (std::size_t i = 0; i < nf; ++i) {
      if (!std::isfinite(v[i])) {
        index = i;
        return std::make_unique<GuardReport>(
            GuardReport{"nonfinite", s_.rank(), s_.step, s_.time, fluid.id[i], f.name, v[i], ""});
      }
    }
  }
  const std::vector<double>* coord[3] = {&fluid.x, &fluid.y, &fluid.z};
  static const char* axis_names[3] = {"position.x", "position.y", "position.z"};
  for (int a = 0; a < 3; ++a) {
    if (d.periodic[a]) continue;
    const auto& c = *coord[a];
    // Beyond an outflow face is not an error: the next list rebuild removes the particle. Nor is
    // beyond a mirror plane: the rebuild reflects it back (fold_into_domain), and till then its
    // image inside stands in for it.
    const bool closed_lower = !d.outflow_lower[a] && !d.symmetry_lower[a];
    const bool closed_upper = !d.outflow_upper[a] && !d.symmetry_upper[a];
    for (std::size_t i = 0; i < nf; ++i)
      if ((closed_lower && c[i] < d.lower[a]) || (closed_upper && c[i] >= d.upper[a])) {
        index = i;
        return std::make_unique<GuardReport>(
            GuardReport{"left-domain", s_.rank(), s_.step, s_.time, fluid.id[i], axis_names[a], c[i],
                        "outside [" + fmt("%.6g", d.lower[a]) + ", " + fmt("%.6g", d.upper[a]) + ")"});
      }
  }
  return nullptr;
}

}  // namespace fracsph
