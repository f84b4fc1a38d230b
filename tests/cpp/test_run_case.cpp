#include <catch2/catch.hpp>

#include <csignal>
#include <stdexcept>

#include "fracsph/app/run_case.hpp"

using namespace fracsph;

namespace {
volatile std::sig_atomic_t g_outer_handler_calls = 0;
extern "C" void count_outer_handler(int) { g_outer_handler_calls = g_outer_handler_calls + 1; }
}  // namespace

TEST_CASE("the run procedure's stop signals are scoped: the handlers before it are back after it", "[run]") {
  // What a library call must not do: leave its own handler behind in the caller's process (a
  // Python session's Ctrl-C, say).
  struct sigaction outer{}, saved_term{}, saved_int{};
  outer.sa_handler = count_outer_handler;
  sigemptyset(&outer.sa_mask);
  sigaction(SIGTERM, &outer, &saved_term);
  sigaction(SIGINT, &outer, &saved_int);
  g_outer_handler_calls = 0;
  {
    const ScopedStopSignals signals;
    REQUIRE(signals.received() == 0);
    std::raise(SIGTERM);  // asks the run to stop; the process goes on
    REQUIRE(signals.received() == SIGTERM);
    std::raise(SIGINT);  // another kind: still the first one named
    REQUIRE(signals.received() == SIGTERM);
    REQUIRE(g_outer_handler_calls == 0);
    REQUIRE_THROWS_AS(ScopedStopSignals(), std::logic_error);  // one at a time
  }
  std::raise(SIGTERM);
  std::raise(SIGINT);
  REQUIRE(g_outer_handler_calls == 2);
  {
    const ScopedStopSignals again;  // the scope ended: a new one may start, with nothing received
    REQUIRE(again.received() == 0);
  }
  sigaction(SIGTERM, &saved_term, nullptr);
  sigaction(SIGINT, &saved_int, nullptr);
}
