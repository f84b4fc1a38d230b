// The run procedure both front ends share (app/run_case.hpp).
#include "fracsph/app/run_case.hpp"

#include <atomic>
#include <csignal>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "fracsph/core/engine.hpp"
#include "fracsph/core/errors.hpp"
#include "fracsph/io/case_file.hpp"
#include "fracsph/io/checkpoint.hpp"

namespace fracsph {

namespace {

// A signal handler can reach only objects of static storage: the received signal, and whether a
// ScopedStopSignals is alive (one at a time).
std::atomic<int> g_received{0};
std::atomic<bool> g_scope_alive{false};
struct sigaction g_previous_term, g_previous_int;

extern "C" void fracsph_on_stop_signal(int sig) {
  int none = 0;
  if (!g_received.compare_exchange_strong(none, sig) && sig == SIGINT && none == SIGINT) {
    // A second Ctrl-C: the user means it. Its default action ends the process now. A repeated
    // SIGTERM is not that: a batch system's and mpirun's forwarded copy often arrive together,
    // and the ranks must still write their checkpoint.
    std::signal(sig, SIG_DFL);
    std::raise(sig);
  }
}

}  // namespace

ScopedStopSignals::ScopedStopSignals() {
  if (g_scope_alive.exchange(true)) throw std::logic_error("ScopedStopSignals: one at a time per process");
  g_received = 0;
  struct sigaction on_stop{};
  on_stop.sa_handler = fracsph_on_stop_signal;
  sigemptyset(&on_stop.sa_mask);
  sigaction(SIGTERM, &on_stop, &g_previous_term);
  sigaction(SIGINT, &on_stop, &g_previous_int);
}

ScopedStopSignals::~ScopedStopSignals() {
  sigaction(SIGTERM, &g_previous_term, nullptr);
  sigaction(SIGINT, &g_previous_int, nullptr);
  g_received = 0;
  g_scope_alive = false;
}

int ScopedStopSignals::received() const { return g_received; }

int run_case_file(const RunRequest& r, std::shared_ptr<Communicator> comm) {
  const bool root = comm->rank() == 0;
  Engine::validate_walltime(r.walltime_s);  // before anything is read or written
  // From here on a stop signal asks for a stop at a step's end, also while the case loads and the
  // engine is set up (a signal then stops the run after its first step, with a checkpoint).
  const ScopedStopSignals signals;
  auto [c, init] = load_case(r.case_path);
  Json doc = c.source;
  if (!r.out_dir.empty()) doc["output"]["directory"] = r.out_dir;
  if (r.quiet) doc["output"]["quiet"] = true;
  if (r.verbose) doc["output"]["quiet"] = false;
  if (r.steps >= 0) {
    doc["time"].erase("t_end");
    doc["time"]["steps"] = r.steps;
  }
  if (r.t_end >= 0) {
    doc["time"].erase("steps");
    doc["time"]["t_end"] = r.t_end;
  }
  const Case run_case = parse_case(doc);
  Engine::validate_duration(run_case.time);  // before the engine opens the output folder
  std::unique_ptr<Engine> engine;
  if (!r.restart.empty()) {
    std::vector<std::string> notes;
    engine = restart_engine(run_case, r.restart, notes, comm);
    if (root)
      for (const auto& n : notes) std::fprintf(stderr, "%s: %s\n", r.program.c_str(), n.c_str());
  } else {
    engine = std::make_unique<Engine>(run_case, init, comm);
  }

  const auto t0 = Clock::now();
  const double walltime = r.walltime_s;
  engine->set_stop_request([&signals, t0, walltime]() -> std::string {
    if (const int sig = signals.received()) return sig == SIGINT ? "SIGINT (Ctrl-C)" : "SIGTERM";
    if (seconds_since(t0) >= walltime) return "wall-time limit " + fmt("%.6g", walltime) + " s reached";
    return "";
  });
  engine->run();
  const char* name = r.program.c_str();
  if (engine->stopped_early()) {
    const char* why = engine->stop_reason().c_str();
    const auto step = static_cast<long long>(engine->step_count());
    if (run_case.output.directory.empty()) {
      if (root) std::fprintf(stderr, "%s: %s at step %lld; no output directory, so no checkpoint\n", name, why, step);
    } else {
      const std::string path = engine->write_checkpoint();
      if (root)
        std::fprintf(stderr, "%s: %s at step %lld: checkpoint %s; continue with --restart latest\n", name, why, step,
                     path.c_str());
    }
    return 0;
  }
  if (!r.quiet && root)
    std::fprintf(stderr, "%s: done, %lld steps, t = %.6e s\n", name, static_cast<long long>(engine->step_count()),
                 engine->time());
  return 0;
}

}  // namespace fracsph
