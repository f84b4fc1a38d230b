#include "fracsph/engine/output_schedule.hpp"

#include <cstdio>

#include "fracsph/io/frame_writer.hpp"
#include "fracsph/parallel/halo.hpp"

namespace fracsph {

OutputSchedule::OutputSchedule(SimState& s, const OutflowFaces& outflow, const Inlets& inlets, const MassLedger& ledger,
                               const Decomposition& decomposition, const Guards& guards, const Watches& watches)
    : s_(s),
      outflow_(outflow),
      inlets_(inlets),
      ledger_(ledger),
      decomposition_(decomposition),
      guards_(guards),
      watches_(watches) {}

std::vector<std::pair<std::string, double>> OutputSchedule::frame_attributes() const {
  auto a = outflow_.frame_attributes();
  for (auto& kv : inlets_.frame_attributes()) a.push_back(std::move(kv));
  for (auto& kv : ledger_.frame_attributes()) a.push_back(std::move(kv));
  for (auto& kv : watches_.frame_attributes()) a.push_back(std::move(kv));
  return a;
}

OutputSchedule::~OutputSchedule() = default;

void OutputSchedule::open() {
  has_output_ = !s_.run_case.output.directory.empty();
  if (!has_output_) return;
  std::unique_ptr<CaseError> error;
  if (s_.rank() == 0) {
    try {
      writer_ = std::make_unique<FrameWriter>(s_.run_case);
    } catch (const CaseError& e) { error = std::make_unique<CaseError>(e); }
  }
  guards_.raise_if_any(error.get());
}

void OutputSchedule::start_schedule() {
  const auto& o = s_.run_case.output;
  if (o.every_time) next_output_time_ = *o.every_time;
  if (o.every_steps) next_output_step_ = *o.every_steps;
}

void OutputSchedule::restore(double next_output_time, std::int64_t next_output_step, const std::string& frames_json) {
  next_output_time_ = next_output_time;
  next_output_step_ = next_output_step;
  if (writer_) writer_->restore_frames(frames_json);
}

std::string OutputSchedule::frames_json() const { return writer_ ? writer_->frames_json() : "[]"; }

void OutputSchedule::write_walls() {
  if (writer_) writer_->write_walls(s_.walls);
}

void OutputSchedule::write_frame() {
  // One frame for all ranks: gathered on rank 0 and sorted by id, so its layout does not depend
  // on the rank count.
  if (!has_output_) return;
  ScopedTimer timer(s_.times.output);
  const ParticleStore all = gather_owned(s_.fluid, *s_.comm, 0, true);
  const auto attributes = frame_attributes();  // collective: on every rank, not only the writer's
  if (writer_) writer_->write_frame(all, s_.time, s_.step, s_.dt, attributes);
}

void OutputSchedule::after_step() {
  if (!has_output_) return;
  const auto& o = s_.run_case.output;
  if (o.every_time && s_.time >= next_output_time_ * (1.0 - 1e-12)) {
    write_frame();
    while (next_output_time_ <= s_.time * (1.0 + 1e-12)) next_output_time_ += *o.every_time;
  } else if (o.every_steps && s_.step >= next_output_step_) {
    write_frame();
    next_output_step_ += *o.every_steps;
  }
}

void OutputSchedule::finish() {
  if (!has_output_) return;
  const ParticleStore all = gather_owned(s_.fluid, *s_.comm, 0, true);
  const auto attributes = frame_attributes();
  if (writer_) writer_->finish(all, s_.time, s_.step, s_.dt, attributes);
}

void OutputSchedule::start_run_call() {
  // last_progress_ runs on across calls: a caller that runs in short calls (a callback every
  // few steps) still gets a line per progress interval.
  wall_start_ = Clock::now();
  progress_step0_ = s_.step;
}

void OutputSchedule::progress(bool force) {
  if (!s_.speaks()) return;
  const double since = seconds_since(last_progress_);
  if (!force && since < s_.run_case.output.progress_interval_s) return;
  const double elapsed = seconds_since(wall_start_);
  const double steps_done = static_cast<double>(s_.step - progress_step0_);
  const double rate = elapsed > 0 ? steps_done * static_cast<double>(s_.n_fluid_total) / elapsed : 0.0;
  // The ETA is this call's, so the line says where the call ends (a script may make several).
  double eta = -1;
  std::string eta_end;
  if (steps_done > 0 && elapsed > 0) {
    if (s_.run_step_end >= 0) {
      eta = static_cast<double>(s_.run_step_end - s_.step) * elapsed / steps_done;
      eta_end = fmt("step %.0f", static_cast<double>(s_.run_step_end));
    } else if (s_.run_t_end >= 0 && s_.time > 0) {
      eta = (s_.run_t_end - s_.time) / s_.dt * elapsed / steps_done;
      eta_end = fmt("t = %.4g s", s_.run_t_end);
    }
  }
  std::fprintf(stderr, "fracsph: step %lld  t = %.6e s  dt = %.3e s (%s)  fluid = %lld  %.3e particle-steps/s",
               static_cast<long long>(s_.step), s_.time, s_.dt, s_.dt_limit.c_str(),
               static_cast<long long>(s_.n_fluid_total), rate);
  if (s_.domain().has_outflow())
    std::fprintf(stderr, "  outflow = %lld (%.4g kg)", static_cast<long long>(outflow_.totals().total_particles()),
                 outflow_.totals().total_mass());
  if (!inlets_.empty())
    std::fprintf(stderr, "  injected %.4g kg (backlog %.3g particles)", inlets_.injected_mass(),
                 inlets_.backlog_mass() / inlets_.particle_mass());
  if (watches_.mach() > 0.0) std::fprintf(stderr, "  Ma %.2f", watches_.mach());
  if (s_.comm->size() > 1)
    std::fprintf(stderr, "  ranks %d, imbalance %.3f", s_.comm->size(), decomposition_.imbalance());
  if (eta >= 0) std::fprintf(stderr, "  ETA %.0f s to %s", eta, eta_end.c_str());
  std::fprintf(stderr, "\n");
  last_progress_ = Clock::now();
}

}  // namespace fracsph
