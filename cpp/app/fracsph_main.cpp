// fracsph-run: runs a case (CASE.json + its particle file) with the same core as the Python
// module, on one rank or under mpirun (every rank reads the case; rank 0 writes the output).
// Exit codes: 0 done, 2 bad input (CaseError), 3 run-time guard (SimulationError),
// 1 anything else.
#include <cstdio>
#include <exception>
#include <limits>
#include <memory>
#include <string>

#include <omp.h>
#include <CLI/CLI.hpp>

#include "fracsph/app/run_case.hpp"
#include "fracsph/core/engine.hpp"
#include "fracsph/core/errors.hpp"
#include "fracsph/io/frame_writer.hpp"
#include "fracsph/parallel/communicator.hpp"

#ifdef FRACSPH_HAVE_MPI
#include <mpi.h>
#endif

namespace {

// MPI_Init before anything else, MPI_Finalize on every way out (an exception included), so
// mpirun sees a clean exit code from every rank.
struct MpiSession {
  MpiSession(int& argc, char**& argv) {
#ifdef FRACSPH_HAVE_MPI
    MPI_Init(&argc, &argv);
#endif
  }
  ~MpiSession() {
#ifdef FRACSPH_HAVE_MPI
    MPI_Finalize();
#endif
  }
};

}  // namespace

int main(int argc, char** argv) {
  MpiSession mpi(argc, argv);
  const auto comm = fracsph::world_communicator();
  const bool root = comm->rank() == 0;
  CLI::App app{"fracsph-run: pairwise-force SPH for water in unsaturated fractured rock"};
  std::string case_path, out_dir;
  std::int64_t steps = -1;
  double t_end = -1;
  int threads = 0;
  bool quiet = false, verbose = false;
  std::string restart;
  double walltime = std::numeric_limits<double>::infinity();
  app.add_option("case", case_path, "case JSON file (written by fracsph Simulation.write_case)")->required();
  app.add_option("-o,--out", out_dir, "output folder (overrides output.directory of the case)");
  app.add_option("--steps", steps, "number of steps (overrides the case's time control)");
  app.add_option("--t-end", t_end, "simulated end time in s (overrides the case's time control)");
  app.add_option("--threads", threads, "OpenMP threads (default: OMP_NUM_THREADS)");
  app.add_option("--restart", restart,
                 "continue from a checkpoint: 'latest' (newest usable one in OUT/checkpoints) or a file");
  app.add_option("--walltime", walltime, "wall-clock limit in s: write a checkpoint and exit 0 when reached");
  app.add_flag("-q,--quiet", quiet, "no progress lines");
  app.add_flag("-v,--verbose", verbose, "progress lines even if the case says output.quiet");
  app.set_version_flag("--version", fracsph::version_string());
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) { return root ? app.exit(e) : (e.get_exit_code()); }

  try {
    if (threads > 0) omp_set_num_threads(threads);
    fracsph::RunRequest request;
    request.case_path = case_path;
    request.out_dir = out_dir;
    request.steps = steps;
    request.t_end = t_end;
    request.restart = restart;
    request.walltime_s = walltime;
    request.quiet = quiet;
    request.verbose = verbose;
    request.program = "fracsph-run";
    return fracsph::run_case_file(request, comm);
  } catch (const fracsph::CaseError& e) {
    // Raised on every rank alike (the engine's checks are collective): rank 0 reports it.
    if (root) std::fprintf(stderr, "fracsph-run: bad input: %s\n", e.what());
    return 2;
  } catch (const fracsph::SimulationError& e) {
    if (root) std::fprintf(stderr, "%s\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fracsph-run: error: %s\n", e.what());
    return 1;
  }
}
