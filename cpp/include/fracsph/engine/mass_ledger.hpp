#pragma once
// The mass ledger and the digital scale (the lab's balance under the blocks, Noffz et al.):
//   balance  M(0) + injected(t) = in the scene(t) + out through the outflow faces(t), to round-off
//            (no particle is made or lost twice); its error is in every frame of a scene with
//            inlets or outflow faces;
//   scale    every output.scale_every simulated seconds a row: time, the outflow mass (exact, and
//            as a balance of output.scale_resolution_ml reads it, volume = mass / rho0), the
//            injected mass, the mass in the scene and the balance's error; OUT/scale.csv is
//            rewritten (atomically) at each row, and the rows are in the checkpoint.
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "fracsph/engine/boundaries.hpp"
#include "fracsph/engine/inlets.hpp"
#include "fracsph/engine/state.hpp"

namespace fracsph {

class MassLedger {
public:
  /// time [s], outflow [kg], outflow as read [mL], injected [kg], in the scene [kg], error [kg]
  using Row = std::array<double, 6>;
  static constexpr const char* kColumns =
      "time_s,outflow_kg,outflow_read_ml,injected_kg,fluid_in_scene_kg,mass_balance_error_kg";

  MassLedger(SimState& s, const OutflowFaces& outflow, const Inlets& inlets)
      : s_(s), outflow_(outflow), inlets_(inlets) {}

  /// A fresh start: the fluid mass now is M(0); the scale's first row. Collective.
  void start();
  /// The scale's row when one is due. Collective.
  void after_step();
  /// Fluid mass on all ranks [kg]. Collective.
  double fluid_mass() const;
  /// M(0) + injected - in the scene - out [kg]. Collective.
  double balance_error() const;
  double initial_mass() const { return initial_mass_; }
  const std::vector<Row>& rows() const { return rows_; }

  /// The ledger as numbers (checkpoint: M(0), the next row's time, the rows), and back.
  std::vector<double> serialize() const;
  void restore(const std::vector<double>& v);
  /// A frame's attributes: fluid mass and balance error (scenes with inlets or outflow faces).
  /// Collective.
  std::vector<std::pair<std::string, double>> frame_attributes() const;

private:
  bool tracked() const;
  /// The balance's error for a fluid mass in the scene already summed (one reduction, not two).
  double error_given(double in_scene) const;
  void sample();
  void write_csv() const;

  SimState& s_;
  const OutflowFaces& outflow_;
  const Inlets& inlets_;
  double initial_mass_ = 0.0;
  double next_row_time_ = 0.0;
  std::vector<Row> rows_;
};

}  // namespace fracsph
