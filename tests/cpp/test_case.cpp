#include <catch2/catch.hpp>

#include "fracsph/core/case.hpp"
#include "fracsph/core/errors.hpp"
#include "test_support.hpp"

using namespace fracsph;

namespace {
std::string error_of(const Json& j) {
  try {
    parse_case(j);
  } catch (const CaseError& e) { return e.what(); }
  return "";
}
}  // namespace

TEST_CASE("case schema: defaults, unknown keys, ranges, missing keys", "[case]") {
  Json j = test::basic_case(1e-3, 1e-2, true);
  Case c = parse_case(j);
  REQUIRE(c.physics.h_over_dx == Approx(3.42));
  REQUIRE(c.physics.gamma == 7.0);
  REQUIRE(c.source["physics"]["mu"] == 1e-3);

  Json bad = j;
  bad["physics"]["c_0"] = 3.0;
  REQUIRE_THAT(error_of(bad), Catch::Contains("did you mean 'c0'"));
  bad = j;
  bad["physics"]["h_over_dx"] = 6.0;
  REQUIRE_THAT(error_of(bad), Catch::Contains("physics.h_over_dx") && Catch::Contains("(1, 5]"));
  bad = j;
  bad["physics"]["dx"] = -1.0;
  REQUIRE_THAT(error_of(bad), Catch::Contains("physics.dx"));
  bad = j;
  bad["physics"].erase("rho0");
  REQUIRE_THAT(error_of(bad), Catch::Contains("missing required case key 'physics.rho0'"));
  bad = j;
  bad["phyiscs"] = bad["physics"];
  REQUIRE_THAT(error_of(bad), Catch::Contains("did you mean 'physics'"));
  bad = j;
  bad["time"]["cfl"] = 1.5;
  REQUIRE_THAT(error_of(bad), Catch::Contains("time.cfl"));
  bad = j;
  bad["domain"]["periodic"] = {true, false};
  REQUIRE_THAT(error_of(bad), Catch::Contains("domain.periodic"));
  bad = j;
  bad["domain"]["upper"] = {1.0, -1.0, 1.0};
  REQUIRE_THAT(error_of(bad), Catch::Contains("domain.upper"));
  bad = j;
  bad["version"] = 99;
  REQUIRE_THAT(error_of(bad), Catch::Contains("version"));
}

TEST_CASE("outflow faces: off by default, per face, refused on a periodic axis", "[case][outflow]") {
  Json j = test::basic_case(1e-3, 1e-2, false);
  Case c = parse_case(j);
  REQUIRE_FALSE(c.domain.has_outflow());
  j["domain"]["outflow_lower"] = {false, false, true};
  c = parse_case(j);
  REQUIRE(c.domain.has_outflow());
  REQUIRE(c.domain.outflow_lower[2]);
  REQUIRE_FALSE(c.domain.outflow_upper[2]);
  j["domain"]["periodic"] = {false, false, true};
  REQUIRE_THAT(error_of(j), Catch::Contains("domain.outflow_lower") && Catch::Contains("axis z is periodic"));
  j["domain"]["periodic"] = {true, false, false};
  j["domain"]["outflow_upper"] = {true, false, false};
  REQUIRE_THAT(error_of(j), Catch::Contains("domain.outflow_upper") && Catch::Contains("axis x is periodic"));
  j["domain"]["outflow_upper"] = {1, 0, 0};
  REQUIRE_THAT(error_of(j), Catch::Contains("domain.outflow_upper") && Catch::Contains("3 booleans"));
}

TEST_CASE("did_you_mean finds close names only", "[case]") {
  REQUIRE(did_you_mean("viscosty", {"mu", "viscosity", "c0"}) == "viscosity");
  REQUIRE(did_you_mean("zzzzzz", {"mu", "c0"}).empty());
}
