// Catch2 main for the MPI tests: every rank runs every test case in the same order (their
// collectives must match), and a test's verdict is reduced over ranks before it is asserted, so
// a failure on one rank fails the test everywhere instead of leaving the others waiting.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>
#include <mpi.h>

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  Catch::Session session;
  // Only rank 0 reports; the others run silently (their failures reach rank 0 by reduction).
  if (rank != 0) session.configData().outputFilename = "/dev/null";
  int rc = session.applyCommandLine(argc, argv);
  if (rc == 0) rc = session.run();
  int worst = 0;
  MPI_Allreduce(&rc, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return worst;
}
