#pragma once
// The one run procedure of both front ends: `fracsph-run CASE.json` (cpp/app/fracsph_main.cpp)
// and `fracsph run CASE.json` (python/fracsph/cli.py, through the bindings) call run_case_file
// with the options they parsed, so the two cannot come to differ in what they do with a case.
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "fracsph/parallel/communicator.hpp"

namespace fracsph {

/// A front end's options, as its command line gave them.
struct RunRequest {
  std::string case_path;    ///< CASE.json (its particle file beside it)
  std::string out_dir;      ///< empty: the case's output.directory
  std::int64_t steps = -1;  ///< >= 0: run this many steps from step 0 (replaces the case's time control)
  double t_end = -1.0;      ///< >= 0: run to this simulated time [s] (replaces the case's time control)
  std::string restart;      ///< empty: a fresh start; "latest" or a checkpoint file
  double walltime_s = std::numeric_limits<double>::infinity();  ///< wall-clock limit [s]
  bool quiet = false;                                           ///< no progress lines (output.quiet = true)
  bool verbose = false;                                         ///< progress lines even if the case says output.quiet
  std::string program = "fracsph-run";                          ///< the name its messages begin with
};

/// While alive, SIGTERM (a batch system's) and SIGINT (Ctrl-C) ask the run to stop at the end
/// of a step instead of ending the process; a second Ctrl-C ends it at once (its default
/// action), a repeated SIGTERM does not (mpirun forwards one beside the batch system's). The handlers that were installed before are put back on destruction, so
/// a library call leaves no signal state behind (Python's own SIGINT handler included). One at a
/// time per process (std::logic_error otherwise).
class ScopedStopSignals {
public:
  ScopedStopSignals();
  ~ScopedStopSignals();
  ScopedStopSignals(const ScopedStopSignals&) = delete;
  ScopedStopSignals& operator=(const ScopedStopSignals&) = delete;
  /// The first signal received since construction, or 0.
  int received() const;
};

/// Loads the case, applies the request's overrides, starts the engine (or continues a
/// checkpoint), runs it under ScopedStopSignals and the wall-time limit, and on an early stop
/// writes a checkpoint (when the case has an output folder) and says how to continue; rank 0
/// prints the lines. The wall-time limit is checked before anything is read or written.
/// Returns 0 (done, or stopped early with its checkpoint); CaseError and SimulationError pass
/// through for the front end to turn into its exit codes (2 and 3), on every rank alike.
int run_case_file(const RunRequest& request, std::shared_ptr<Communicator> comm);

}  // namespace fracsph
