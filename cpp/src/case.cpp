#include "fracsph/core/case.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

#include "fracsph/core/errors.hpp"
#include "case_schema.hpp"

namespace fracsph {
namespace {

using namespace schema_table;

const std::vector<std::string> kTopKeys = {"format",    "version", "physics", "domain",   "time",
                                           "neighbors", "output",  "inlets",  "particles"};

/// How deep `v` nests (a scalar: 0), without recursion: a value nested 1e5 deep must not
/// overflow the stack of the code that reports it.
std::size_t nesting_depth(const Json& v) {
  std::size_t deepest = 0;
  std::vector<std::pair<const Json*, std::size_t>> todo{{&v, 0}};
  while (!todo.empty()) {
    const auto [node, depth] = todo.back();
    todo.pop_back();
    if (!node->is_structured()) continue;
    deepest = std::max(deepest, depth + 1);
    for (const Json& child : *node) todo.emplace_back(&child, depth + 1);
  }
  return deepest;
}

/// A value as an error message shows it: its JSON, cut to 120 characters; a value nested more
/// than kShownDepth deep by its depth alone (dump() recurses once per level).
std::string shown(const Json& v) {
  constexpr std::size_t kShownDepth = 16, kShownLength = 120;
  const std::size_t depth = nesting_depth(v);
  if (depth > kShownDepth)
    return std::string(v.is_array() ? "[" : "{") + "... nested " + std::to_string(depth) + " deep";
  std::string text = v.dump(-1, ' ', true);  // ASCII (\u escapes): a cut never splits a character
  if (text.size() > kShownLength) text = text.substr(0, kShownLength) + "...";
  return text;
}

[[noreturn]] void fail(const std::string& key, const Json& value, const std::string& allowed, const std::string& why) {
  std::string v = shown(value);
  throw CaseError(key, v, allowed, "case key '" + key + "' = " + v + ": " + why + " (allowed: " + allowed + ")");
}

void check_number(const std::string& key, const KeySpec& k, const Json& v, double x) {
  if (!std::isfinite(x)) fail(key, v, range_text(k), "must be finite");
  bool below = k.lo_open ? !(x > k.lo) : !(x >= k.lo);
  bool above = k.hi_open ? !(x < k.hi) : !(x <= k.hi);
  if (below || above) fail(key, v, range_text(k), "outside the allowed range");
}

void check_key(const std::string& section, const KeySpec& k, const Json& v) {
  const std::string key = section + "." + k.name;
  switch (k.type) {
    case KeyType::number:
      if (!v.is_number()) fail(key, v, type_name(k.type), "wrong type");
      check_number(key, k, v, v.get<double>());
      break;
    case KeyType::integer:
      if (!v.is_number_integer()) fail(key, v, type_name(k.type), "wrong type");
      check_number(key, k, v, static_cast<double>(v.get<std::int64_t>()));
      break;
    case KeyType::boolean:
      if (!v.is_boolean()) fail(key, v, type_name(k.type), "wrong type");
      break;
    case KeyType::vec3:
      if (!v.is_array() || v.size() != 3) fail(key, v, type_name(k.type), "wrong type");
      for (const auto& c : v) {
        if (!c.is_number()) fail(key, v, type_name(k.type), "wrong type");
        if (!std::isfinite(c.get<double>())) fail(key, v, "finite numbers", "must be finite");
      }
      break;
    case KeyType::bool3:
      if (!v.is_array() || v.size() != 3) fail(key, v, type_name(k.type), "wrong type");
      for (const auto& c : v)
        if (!c.is_boolean()) fail(key, v, type_name(k.type), "wrong type");
      break;
    case KeyType::string:
      if (!v.is_string()) fail(key, v, type_name(k.type), "wrong type");
      if (*k.choices) {
        std::vector<std::string> allowed;
        std::string c = k.choices;
        for (std::size_t a = 0, b; a <= c.size(); a = b + 1) {
          b = c.find(',', a);
          if (b == std::string::npos) b = c.size();
          allowed.push_back(c.substr(a, b - a));
        }
        const std::string got = v.get<std::string>();
        if (std::find(allowed.begin(), allowed.end(), got) == allowed.end()) {
          std::string hint = did_you_mean(got, allowed);
          fail(key, v, c, hint.empty() ? "not one of the allowed values" : "not allowed; did you mean '" + hint + "'?");
        }
      }
      break;
  }
}

const SectionSpec& find_section(const std::string& name) {
  for (const auto& s : schema())
    if (name == s.name) return s;
  std::vector<std::string> names;
  for (const auto& s : schema()) names.emplace_back(s.name);
  std::string hint = did_you_mean(name, names);
  throw CaseError(name, "", "",
                  "unknown case section '" + name + "'" + (hint.empty() ? "" : "; did you mean '" + hint + "'?"));
}

/// Validates a section and returns it with defaults filled in.
Json complete_section(const SectionSpec& spec, const Json& given) {
  if (!given.is_object()) fail(spec.name, given, "an object", "a case section must be a JSON object");
  std::vector<std::string> names;
  for (const auto& k : spec.keys) names.emplace_back(k.name);
  for (auto it = given.begin(); it != given.end(); ++it) {
    if (std::find(names.begin(), names.end(), it.key()) == names.end()) {
      std::string hint = did_you_mean(it.key(), names);
      throw CaseError(std::string(spec.name) + "." + it.key(), shown(it.value()), "",
                      "unknown case key '" + std::string(spec.name) + "." + it.key() + "'" +
                          (hint.empty() ? "" : "; did you mean '" + hint + "'?"));
    }
  }
  Json out = Json::object();
  for (const auto& k : spec.keys) {
    auto it = given.find(k.name);
    if (it == given.end() || it->is_null()) {
      if (k.required)
        throw CaseError(std::string(spec.name) + "." + k.name, "", range_text(k),
                        "missing required case key '" + std::string(spec.name) + "." + k.name + "' (" + k.doc + ", " +
                            k.unit + ")");
      if (!k.default_value.is_null()) out[k.name] = k.default_value;
      continue;
    }
    check_key(spec.name, k, *it);
    out[k.name] = *it;
  }
  return out;
}

Vec3d vec3(const Json& j) { return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()}; }

}  // namespace

std::string did_you_mean(const std::string& word, const std::vector<std::string>& known) {
  auto distance = [](const std::string& a, const std::string& b) {
    std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
      cur[0] = i;
      for (std::size_t j = 1; j <= b.size(); ++j) {
        std::size_t sub = prev[j - 1] + (std::tolower(a[i - 1]) == std::tolower(b[j - 1]) ? 0 : 1);
        cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
      }
      std::swap(prev, cur);
    }
    return prev[b.size()];
  };
  std::string best;
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  for (const auto& k : known) {
    std::size_t d = distance(word, k);
    if (d < best_d) {
      best_d = d;
      best = k;
    }
  }
  std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
  return best_d <= limit ? best : std::string();
}

void validate_section(const std::string& section, const Json& value) { complete_section(find_section(section), value); }

/// The case's "inlets" list, completed, and its typed entries; each entry's keys are named
/// inlets[k].key in errors. Checks that need the physics (dx) are made here too.
static std::vector<InletParams> parse_inlets(const Json& document, double dx, Json& full) {
  std::vector<InletParams> inlets;
  full["inlets"] = Json::array();
  if (!document.contains("inlets")) return inlets;
  const Json& list = document["inlets"];
  if (!list.is_array()) fail("inlets", list, "a list of inlet objects", "wrong type");
  for (std::size_t k = 0; k < list.size(); ++k) {
    const std::string name = "inlets[" + std::to_string(k) + "]";
    SectionSpec spec = inlet_spec();
    spec.name = name.c_str();
    const Json e = complete_section(spec, list[k]);
    InletParams in;
    in.kind = e["kind"].get<std::string>() == "area" ? InletParams::Kind::area : InletParams::Kind::tube;
    in.center = vec3(e["center"]);
    in.direction = vec3(e["direction"]);
    const double norm = std::sqrt(in.direction[0] * in.direction[0] + in.direction[1] * in.direction[1] +
                                  in.direction[2] * in.direction[2]);
    if (!(norm > 0.0)) fail(name + ".direction", e["direction"], "a non-zero vector", "has no direction");
    for (double& c : in.direction) c /= norm;
    in.inner_diameter = e["inner_diameter"];
    in.drive_length = e["drive_length"];
    in.edge1 = vec3(e["edge1"]);
    in.edge2 = vec3(e["edge2"]);
    in.flow_rate = e["flow_rate"];
    if (e.contains("speed")) in.speed = e["speed"].get<double>();
    in.start = e["start"];
    if (e.contains("stop")) in.stop = e["stop"].get<double>();
    if (!(in.stop > in.start))
      fail(name + ".stop", e["stop"], "> " + name + ".start = " + e["start"].dump() + " s",
           "the flow stops before it starts");
    in.seed = e["seed"].get<std::uint64_t>();
    in.rate_noise = e["rate_noise"];
    in.rate_noise_time = e["rate_noise_time"];
    in.position_jitter_over_dx = e["position_jitter_over_dx"];
    in.min_spacing_over_dx = e["min_spacing_over_dx"];
    if (in.kind == InletParams::Kind::tube && !(in.inner_diameter >= 2.0 * dx)) {
      std::ostringstream o;
      o << ">= 2 dx = " << 2.0 * dx << " m";
      fail(name + ".inner_diameter", e["inner_diameter"], o.str(),
           "a tube narrower than two spacings has no emission site a spacing from its wall");
    }
    if (in.kind == InletParams::Kind::area) {
      const auto& a1 = in.edge1;
      if (!(a1[0] * a1[0] + a1[1] * a1[1] + a1[2] * a1[2] > 0.0))
        fail(name + ".edge1", e["edge1"], "a non-zero vector", "an area or line source needs an extent");
      // Its positions are seeded random draws over the parallelogram already: a jitter of them
      // would add nothing, and a key that does nothing must not look as if it did.
      if (in.position_jitter_over_dx != 0.0)
        fail(name + ".position_jitter_over_dx", e["position_jitter_over_dx"], "0 for an area source",
             "an area source draws its positions at random from its seed; position jitter moves a tube's lattice "
             "sites (vary the seed for another draw)");
    }
    full["inlets"].push_back(e);
    inlets.push_back(in);
  }
  return inlets;
}

Case parse_case(const Json& document) {
  if (!document.is_object())
    throw CaseError("case", shown(document), "a JSON object",
                    std::string("a case must be a JSON object, not ") + document.type_name());
  for (auto it = document.begin(); it != document.end(); ++it) {
    if (std::find(kTopKeys.begin(), kTopKeys.end(), it.key()) == kTopKeys.end()) {
      std::string hint = did_you_mean(it.key(), kTopKeys);
      throw CaseError(it.key(), shown(it.value()), "",
                      "unknown case key '" + it.key() + "'" + (hint.empty() ? "" : "; did you mean '" + hint + "'?"));
    }
  }
  if (document.contains("format") && document["format"] != "fracsph-case")
    fail("format", document["format"], "\"fracsph-case\"", "not a fracsph case");
  if (document.contains("version") &&
      (!document["version"].is_number_integer() || document["version"].get<int>() != kCaseFormatVersion))
    fail("version", document["version"], std::to_string(kCaseFormatVersion),
         "case written by an incompatible fracsph version");

  Case c;
  Json full = Json::object();
  full["format"] = "fracsph-case";
  full["version"] = kCaseFormatVersion;
  for (const auto& s : schema()) {
    Json given = document.contains(s.name) ? document[s.name] : Json::object();
    full[s.name] = complete_section(s, given);
  }
  if (document.contains("particles")) {
    if (!document["particles"].is_string()) fail("particles", document["particles"], "a file name", "wrong type");
    full["particles"] = document["particles"];
    c.particles_file = document["particles"].get<std::string>();
  }

  const Json& p = full["physics"];
  c.physics.dx = p["dx"];
  c.physics.h_over_dx = p["h_over_dx"];
  c.physics.rho0 = p["rho0"];
  c.physics.c0 = p["c0"];
  c.physics.gamma = p["gamma"];
  c.physics.p0 = p["p0"];
  if (p.contains("pressure_floor")) c.physics.pressure_floor = p["pressure_floor"].get<double>();
  c.physics.mu = p["mu"];
  if (p.contains("wall_viscosity")) c.physics.wall_viscosity = p["wall_viscosity"].get<double>();
  c.physics.contact_line_friction = p["contact_line_friction"];
  c.physics.artificial_stress = p["artificial_stress"];
  c.physics.particle_shifting = p["particle_shifting"];
  c.physics.eta2_over_h2 = p["eta2_over_h2"];
  c.physics.wall_beta_max = p["wall_beta_max"];
  c.physics.body_force = vec3(p["body_force"]);
  c.physics.rho_wall = p["rho_wall"];
  c.physics.walls_in_density = p["walls_in_density"];
  c.physics.bounce_back = p["bounce_back"];
  c.physics.bounce_back_beta = p["bounce_back_beta"];
  c.physics.bounce_back_keep_velocity = p["bounce_back_velocity"].get<std::string>() == "keep";
  c.physics.surface_tension_hint = p["surface_tension_hint"];
  c.physics.pair_force = p["pair_force"].get<std::string>();
  c.physics.s_ff = p["s_ff"];
  if (p.contains("pair_force_A")) c.physics.pair_force_A = p["pair_force_A"].get<double>();
  if (p.contains("pair_force_B")) c.physics.pair_force_B = p["pair_force_B"].get<double>();
  if (p.contains("pair_force_h1_over_h")) c.physics.pair_force_h1 = p["pair_force_h1_over_h"].get<double>();
  if (p.contains("pair_force_h2_over_h")) c.physics.pair_force_h2 = p["pair_force_h2_over_h"].get<double>();
  c.physics.pair_force_core = p["pair_force_core"];
  c.physics.pair_force_core_h = p["pair_force_core_over_h"];
  if (c.physics.pair_force_core > 0.0 && (c.physics.pair_force == "cosine" || c.physics.pair_force == "none"))
    throw CaseError(
        "physics.pair_force_core", shown(p["pair_force_core"]),
        "pair_force literal, literal_core, repulsive_core or attractive_only",
        "the short core (pair_force_core) adds to the spline profiles, not to '" + c.physics.pair_force + "'");
  if ((c.physics.pair_force_A || c.physics.pair_force_B || c.physics.pair_force_h1 || c.physics.pair_force_h2) &&
      c.physics.pair_force == "cosine")
    throw CaseError("physics.pair_force_A", "", "pair_force literal, repulsive_core or attractive_only",
                    "the pair_force_A/B/h1/h2 overrides apply to the two-spline profiles, not to 'cosine'");
  c.physics.s_sf = p["s_sf"];

  const Json& d = full["domain"];
  c.domain.lower = vec3(d["lower"]);
  c.domain.upper = vec3(d["upper"]);
  for (int a = 0; a < 3; ++a) {
    c.domain.periodic[a] = d["periodic"][a].get<bool>();
    c.domain.outflow_lower[a] = d["outflow_lower"][a].get<bool>();
    c.domain.outflow_upper[a] = d["outflow_upper"][a].get<bool>();
    if (c.domain.periodic[a] && (c.domain.outflow_lower[a] || c.domain.outflow_upper[a])) {
      const std::string name = c.domain.outflow_lower[a] ? "outflow_lower" : "outflow_upper";
      const std::string value = d[name].dump();
      throw CaseError("domain." + name, value, "false on a periodic axis",
                      "case key 'domain." + name + "' = " + value + ": axis " + std::string(1, "xyz"[a]) +
                          " is periodic (domain.periodic), so its faces cannot be outflow faces");
    }
    c.domain.symmetry_lower[a] = d["symmetry_lower"][a].get<bool>();
    c.domain.symmetry_upper[a] = d["symmetry_upper"][a].get<bool>();
    for (const char* side : {"lower", "upper"}) {
      const bool lower = side[0] == 'l';
      if (!(lower ? c.domain.symmetry_lower[a] : c.domain.symmetry_upper[a])) continue;
      const std::string name = std::string("symmetry_") + side, value = d[name].dump();
      const std::string where =
          "case key 'domain." + name + "' = " + value + ": the " + side + " face of axis " + std::string(1, "xyz"[a]);
      if (c.domain.periodic[a])
        throw CaseError("domain." + name, value, "false on a periodic axis",
                        where + " cannot be a mirror plane: the axis is periodic (domain.periodic)");
      if (lower ? c.domain.outflow_lower[a] : c.domain.outflow_upper[a])
        throw CaseError("domain." + name, value, "false on an outflow face",
                        where + " is an outflow face (domain.outflow_" + side + "), so it cannot be a mirror plane");
    }
  }
  for (int a = 0; a < 3; ++a) {
    if (!(c.domain.upper[a] > c.domain.lower[a])) {
      std::ostringstream o;
      o << "domain.upper[" << a << "] = " << c.domain.upper[a] << " must exceed domain.lower[" << a
        << "] = " << c.domain.lower[a];
      throw CaseError("domain.upper", d["upper"].dump(), "> domain.lower", o.str());
    }
  }

  const Json& t = full["time"];
  c.time.cfl = t["cfl"];
  c.time.viscous_factor = t["viscous_factor"];
  if (t.contains("dt")) c.time.dt = t["dt"].get<double>();
  if (t.contains("dt_max")) c.time.dt_max = t["dt_max"].get<double>();
  c.time.dt_min = t["dt_min"];
  if (t.contains("t_end")) c.time.t_end = t["t_end"].get<double>();
  if (t.contains("steps")) c.time.steps = t["steps"].get<std::int64_t>();
  if (c.time.t_end && c.time.steps)
    throw CaseError("time.steps", t["steps"].dump(), "either time.t_end or time.steps",
                    "give either time.t_end or time.steps, not both");

  const Json& n = full["neighbors"];
  c.neighbors.skin_over_h = n["skin_over_h"];
  c.neighbors.sort_every = n["sort_every"];
  c.neighbors.reproducible = n["reproducible"];
  c.neighbors.rebalance_threshold = n["rebalance_threshold"];
  c.neighbors.watch_every_steps = n["watch_every_steps"].get<std::int64_t>();
  c.neighbors.collapse_distance_over_dx = n["collapse_distance_over_dx"];
  c.neighbors.collapse_fraction = n["collapse_fraction"];
  c.neighbors.collapse_stop = n["collapse_action"].get<std::string>() == "stop";
  c.neighbors.collapse_persist_steps = n["collapse_persist_steps"].get<std::int64_t>();
  c.neighbors.agitation_limit = n["agitation_limit"];
  c.neighbors.agitation_persist_steps = n["agitation_persist_steps"].get<std::int64_t>();
  c.neighbors.agitation_stop = n["agitation_action"].get<std::string>() == "stop";
  c.neighbors.mach_warn = n["mach_warn"];
  c.neighbors.mach_limit = n["mach_limit"];
  c.neighbors.mach_persist_steps = n["mach_persist_steps"].get<std::int64_t>();
  if (c.neighbors.mach_warn > 0.0 && c.neighbors.mach_limit > 0.0 && c.neighbors.mach_warn > c.neighbors.mach_limit)
    fail("neighbors.mach_warn", n["mach_warn"], "<= neighbors.mach_limit = " + n["mach_limit"].dump(),
         "the Mach warning must come before the Mach guard");

  const Json& o = full["output"];
  c.output.directory = o["directory"];
  c.output.dump_directory = o["dump_directory"];
  if (o.contains("every_time")) c.output.every_time = o["every_time"].get<double>();
  if (o.contains("every_steps")) c.output.every_steps = o["every_steps"].get<std::int64_t>();
  if (c.output.every_time && c.output.every_steps)
    throw CaseError("output.every_steps", o["every_steps"].dump(), "either every_time or every_steps",
                    "give either output.every_time or output.every_steps, not both");
  c.output.progress_interval_s = o["progress_interval_s"];
  if (o.contains("checkpoint_every_steps"))
    c.output.checkpoint_every_steps = o["checkpoint_every_steps"].get<std::int64_t>();
  c.output.checkpoint_keep = o["checkpoint_keep"].get<int>();
  if (o.contains("scale_every")) c.output.scale_every = o["scale_every"].get<double>();
  c.output.scale_resolution_ml = o["scale_resolution_ml"];
  c.output.quiet = o["quiet"];
  c.inlets = parse_inlets(document, c.physics.dx, full);
  c.source = full;
  return c;
}

std::string GuardReport::line() const {
  std::ostringstream o;
  o.precision(10);
  o << "FRACSPH-ERROR kind=" << kind << " rank=" << rank << " step=" << step << " time=" << time
    << " particle_id=" << particle_id << " field=" << field << " value=" << value;
  if (!detail.empty()) o << " detail=\"" << detail << "\"";
  return o.str();
}

}  // namespace fracsph
