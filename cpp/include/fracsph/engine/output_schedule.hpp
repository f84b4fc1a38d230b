#pragma once
// Output: frames (HDF5 + XDMF, one layout for any rank count: gathered on rank 0, sorted by id)
// on the case's schedule (output.every_time or every_steps), and the progress line on stderr
// (every output.progress_interval_s of wall time, with the ETA of the current run call).
#include <cstdint>
#include <memory>
#include <string>

#include "fracsph/engine/boundaries.hpp"
#include "fracsph/engine/decomposition.hpp"
#include "fracsph/engine/guards.hpp"
#include "fracsph/engine/inlets.hpp"
#include "fracsph/engine/mass_ledger.hpp"
#include "fracsph/engine/state.hpp"
#include "fracsph/engine/watches.hpp"

namespace fracsph {

class FrameWriter;

class OutputSchedule {
public:
  OutputSchedule(SimState& s, const OutflowFaces& outflow, const Inlets& inlets, const MassLedger& ledger,
                 const Decomposition& decomposition, const Guards& guards, const Watches& watches);
  ~OutputSchedule();

  /// Creates the frame writer on rank 0 when the case has an output folder (a folder that
  /// cannot be written is a CaseError on every rank). Collective.
  void open();
  /// The first output times of a fresh run, from the case's schedule.
  void start_schedule();
  /// A restart: the checkpoint's schedule and the frames written so far (the XDMF index goes on).
  void restore(double next_output_time, std::int64_t next_output_step, const std::string& frames_json);
  double next_output_time() const { return next_output_time_; }
  std::int64_t next_output_step() const { return next_output_step_; }
  /// The frames written so far, as JSON (for a checkpoint).
  std::string frames_json() const;

  /// A frame's attributes beyond time, step and dt: outflow and inlet totals, the mass balance,
  /// the Mach number.
  /// Collective.
  std::vector<std::pair<std::string, double>> frame_attributes() const;
  /// Writes the walls' file (once per run; rank 0).
  void write_walls();
  /// Writes a frame now (no-op without an output folder). Collective.
  void write_frame();
  /// A frame when the schedule says one is due. Collective.
  void after_step();
  /// The last frame (unless the latest is at this step) and the final index. Collective.
  void finish();
  bool has_output() const { return has_output_; }

  /// Restarts the clock of the progress line's rate and ETA (at the start of a run call).
  void start_run_call();
  /// Both progress clocks start now (at the end of an engine's construction).
  void reset_clocks() { wall_start_ = last_progress_ = Clock::now(); }
  /// The progress line, when progress_interval_s has passed since the last (or `force`).
  void progress(bool force);

private:
  SimState& s_;
  const OutflowFaces& outflow_;
  const Inlets& inlets_;
  const MassLedger& ledger_;
  const Decomposition& decomposition_;
  const Guards& guards_;
  const Watches& watches_;
  bool has_output_ = false;              ///< output.directory set (frames are gathered then)
  std::unique_ptr<FrameWriter> writer_;  ///< rank 0 only
  double next_output_time_ = 0;
  std::int64_t next_output_step_ = 0;
  Clock::time_point wall_start_ = Clock::now(), last_progress_ = Clock::now();
  std::int64_t progress_step0_ = 0;
};

}  // namespace fracsph
