// Run control (the step loops, stop requests, signals and wall-time limits) and checkpoints.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "fracsph/core/engine.hpp"
#include "fracsph/io/checkpoint.hpp"
#include "fracsph/parallel/halo.hpp"

namespace fracsph {

void Engine::validate_walltime(double walltime_s) {
  // The one check of the limit, for both front ends; +infinity is "no limit".
  if (!(walltime_s > 0.0)) throw CaseError("--walltime", fmt("%g", walltime_s), "> 0 s", "--walltime must be > 0 s");
}

void Engine::validate_duration(const TimeParams& time) {
  if (!time.steps && !time.t_end)
    throw CaseError("time.t_end", "", "time.t_end or time.steps",
                    "the case says neither time.t_end nor time.steps: how long should it run?");
}

bool Engine::stop_requested() {
  if (!stop_request_) return false;  // set on every rank alike by the front end, or on none
  std::string reason = stop_request_();
  const int who = s_.comm->first_rank_with(!reason.empty());
  if (who < 0) return false;
  // Every rank stops at this step and names the same reason (the lowest requesting rank's).
  if (s_.comm->rank() != who) reason.clear();
  s_.comm->broadcast(reason, who);
  stop_reason_ = reason;
  return true;
}

namespace {
/// Clears where the run call ends (the progress line's ETA, dt's landing on t_end) when the call
/// returns or throws.
struct RunCallEnd {
  SimState& s;
  ~RunCallEnd() { s.run_step_end = -1, s.run_t_end = -1; }
};
}  // namespace

void Engine::run_steps(std::int64_t n) {
  output_.start_run_call();
  s_.run_step_end = s_.step + n;
  const RunCallEnd end{s_};
  for (std::int64_t k = 0; k < n; ++k) {
    step();
    if (stop_requested()) {
      stopped_early_ = true;
      break;
    }
  }
}

void Engine::run_until(double t_end, std::int64_t max_steps) {
  output_.start_run_call();
  s_.run_t_end = t_end;
  const RunCallEnd end{s_};
  const std::int64_t stop = max_steps >= 0 ? s_.step + max_steps : -1;
  while (s_.time < t_end * (1.0 - 1e-14) && (stop < 0 || s_.step < stop)) {
    step();
    if (stop_requested()) {
      stopped_early_ = true;
      break;
    }
  }
}

void Engine::run() {
  // time.steps counts from step 0, so a restarted run stops where the uninterrupted one would.
  if (s_.run_case.time.steps)
    run_steps(std::max<std::int64_t>(0, *s_.run_case.time.steps - s_.step));
  else if (s_.run_case.time.t_end)
    run_until(*s_.run_case.time.t_end);
  else
    validate_duration(s_.run_case.time);
  output_.progress(true);
  finish_output();
}

std::string Engine::write_checkpoint() {
  if (s_.run_case.output.directory.empty())
    throw CaseError("output.directory", "\"\"", "an output folder",
                    "write_checkpoint needs output.directory: checkpoints go to OUT/checkpoints");
  // The restart rebuilds at the positions of the last rebuild, in its order: that is this store
  // only between steps (a step that a guard stopped part-way may have added or removed fluid).
  if (s_.comm->max(static_cast<std::int64_t>(s_.lists_stale || lists_.x_at_build.size() != s_.fluid.n_owned())) > 0)
    throw CaseError("checkpoint", "step " + std::to_string(s_.step), "a run at a whole step",
                    "write_checkpoint: the last step stopped part-way (fluid entered or left and the lists were "
                    "not rebuilt): no checkpoint can be written now; continue from the previous one");
  ScopedTimer timer(s_.times.output);
  // No list rebuild here: it would reorder the pair sums and so change this run's trajectory.
  // The restart rebuilds at each particle's position at the last rebuild instead (checkpoint.hpp).
  // Fluid rows: every rank's particles in rank order (not sorted), so a restart on as many ranks
  // takes each rank's rows back in the order it had them. Walls: every rank holds them all.
  std::vector<std::int64_t> counts;
  const ParticleStore all = gather_owned(s_.fluid, *s_.comm, 0, false, &counts);
  std::vector<double> at_build(3 * s_.fluid.n_owned());
  for (std::size_t i = 0; i < s_.fluid.n_owned(); ++i)
    at_build[3 * i] = lists_.x_at_build[i], at_build[3 * i + 1] = lists_.y_at_build[i],
                 at_build[3 * i + 2] = lists_.z_at_build[i];
  std::vector<std::int64_t> at_build_counts;
  at_build = s_.comm->gather(at_build, 0, at_build_counts);             // collective, rank order as `all`
  const double contact_line_rate = s_.comm->max(s_.contact_line_rate);  // collective
  std::string path;
  if (s_.comm->rank() == 0) {
    Checkpoint cp;
    cp.n_fluid = all.n_owned();
    cp.put_rows(all, 0);
    cp.put_rows(s_.walls, cp.n_fluid);
    cp.position_at_build = std::move(at_build);
    RestartState& st = cp.state;
    st.step = s_.step;
    st.rebuilds = s_.rebuilds;
    st.bounce_backs = bounce_back_.count();
    const OutflowTotals& outflow = outflow_faces_.totals();
    st.outflow_particles.assign(outflow.particles.begin(), outflow.particles.end());
    st.outflow_mass.assign(outflow.mass.begin(), outflow.mass.end());
    st.inlet_state = inlets_.serialize();
    st.ledger = ledger_.serialize();
    st.watches = watches_.serialize();
    st.time = s_.time;
    st.dt = s_.dt;
    st.dt_limit = s_.dt_limit;
    st.contact_line_rate = contact_line_rate;
    st.next_id = s_.next_id;
    st.next_output_time = output_.next_output_time();
    st.next_output_step = output_.next_output_step();
    st.frames_json = output_.frames_json();
    st.ranks = s_.comm->size();
    st.rank_counts = counts;
    st.partition = decomposition_.partition().serialize();
    cp.case_json = s_.run_case.source.dump();
    char name[64];
    std::snprintf(name, sizeof name, "checkpoint_%012lld.h5", static_cast<long long>(s_.step));
    const std::string dir = s_.run_case.output.directory + "/checkpoints";
    std::filesystem::create_directories(dir);
    path = dir + "/" + name;
    write_checkpoint_file(path, cp);
    prune_checkpoints(dir, static_cast<std::size_t>(s_.run_case.output.checkpoint_keep));
  }
  // Every rank returns once the file is complete on disk.
  s_.comm->broadcast(path, 0);
  return path;
}

}  // namespace fracsph
