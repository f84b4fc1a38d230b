#include "fracsph/engine/mass_ledger.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "fracsph/core/errors.hpp"

namespace fracsph {

bool MassLedger::tracked() const { return s_.domain().has_outflow() || !inlets_.empty(); }

double MassLedger::fluid_mass() const {
  double m = 0.0;
  for (std::size_t i = 0; i < s_.fluid.n_owned(); ++i) m += s_.fluid.m[i];
  return s_.comm->sum(m);
}

double MassLedger::balance_error() const { return error_given(fluid_mass()); }

double MassLedger::error_given(double in_scene) const {
  return initial_mass_ + inlets_.injected_mass() - in_scene - outflow_.totals().total_mass();
}

void MassLedger::start() {
  initial_mass_ = fluid_mass();
  next_row_time_ = 0.0;
  rows_.clear();
  after_step();
}

void MassLedger::after_step() {
  const auto& every = s_.run_case.output.scale_every;
  if (!every || s_.time < next_row_time_ * (1.0 - 1e-12)) return;
  sample();
  while (next_row_time_ <= s_.time * (1.0 + 1e-12)) next_row_time_ += *every;
}

void MassLedger::sample() {
  ScopedTimer timer(s_.times.ledger);
  const double out = outflow_.totals().total_mass(), in_scene = fluid_mass();
  const double injected = inlets_.injected_mass();
  const double resolution_ml = s_.run_case.output.scale_resolution_ml;
  const double out_ml = out / s_.physics().rho0 * 1e6;
  const double read_ml = resolution_ml > 0.0 ? std::floor(out_ml / resolution_ml + 1e-9) * resolution_ml : out_ml;
  rows_.push_back({s_.time, out, read_ml, injected, in_scene, error_given(in_scene)});
  write_csv();
}

void MassLedger::write_csv() const {
  const std::string& dir = s_.run_case.output.directory;
  if (dir.empty() || s_.rank() != 0) return;
  const std::string path = dir + "/scale.csv", tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    f.precision(17);
    f << "# fracsph digital scale: mass through the outflow faces against time; outflow_read_ml as a balance of "
      << s_.run_case.output.scale_resolution_ml << " mL reads it (volume = mass / rho0)\n"
      << kColumns << "\n";
    for (const Row& r : rows_)
      f << r[0] << "," << r[1] << "," << r[2] << "," << r[3] << "," << r[4] << "," << r[5] << "\n";
    if (!f) throw CaseError("output.directory", dir, "a writable folder", "cannot write " + tmp);
  }
  std::filesystem::rename(tmp, path);
}

std::vector<double> MassLedger::serialize() const {
  std::vector<double> v{initial_mass_, next_row_time_};
  for (const Row& r : rows_) v.insert(v.end(), r.begin(), r.end());
  return v;
}

void MassLedger::restore(const std::vector<double>& v) {
  if (v.size() < 2 || (v.size() - 2) % 6 != 0) {  // a checkpoint from before the ledger: start now
    start();
    return;
  }
  initial_mass_ = v[0];
  next_row_time_ = v[1];
  rows_.clear();
  for (std::size_t k = 2; k < v.size(); k += 6)
    rows_.push_back({v[k], v[k + 1], v[k + 2], v[k + 3], v[k + 4], v[k + 5]});
  write_csv();
}

std::vector<std::pair<std::string, double>> MassLedger::frame_attributes() const {
  if (!tracked()) return {};
  const double scene = fluid_mass();
  return {{"fluid_mass_kg", scene}, {"mass_balance_error_kg", error_given(scene)}};
}

}  // namespace fracsph
