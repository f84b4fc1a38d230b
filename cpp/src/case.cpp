#include "fracsph/core/case.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "fracsph/core/errors.hpp"

namespace fracsph {
namespace {

enum class KeyType { number, integer, boolean, vec3, bool3, string };

struct KeySpec {
  const char* name;
  KeyType type;
  bool required;
  Json default_value;  // null: no default (optional key that may be absent)
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  const char* unit = "";
  const char* doc = "";
  const char* choices = "";   // for strings: the allowed values, comma separated
};

constexpr double inf = std::numeric_limits<double>::infinity();

struct SectionSpec {
  const char* name;
  std::vector<KeySpec> keys;
};

const std::vector<SectionSpec>& schema() {
  static const std::vector<SectionSpec> s = {
      {"physics",
       {
           {"dx", KeyType::number, true, nullptr, 0, inf, true, true, "m", "lattice spacing; particle mass m = rho dx^3"},
           {"h_over_dx", KeyType::number, false, 3.42, 1, 5, true, false, "1", "kernel support h / dx (physics.md s1)"},
           {"rho0", KeyType::number, true, nullptr, 0, inf, true, true, "kg/m^3", "fluid EOS reference density"},
           {"c0", KeyType::number, true, nullptr, 0, inf, true, true, "m/s", "artificial speed of sound"},
           {"gamma", KeyType::number, false, 7.0, 1, 20, false, false, "1", "Tait exponent"},
           {"p0", KeyType::number, false, 0.0, -inf, inf, true, true, "Pa", "background pressure"},
           {"pressure_floor", KeyType::number, false, nullptr, -inf, inf, true, true, "Pa", "clamp EOS pressure from below (unset: no clamp)"},
           {"mu", KeyType::number, false, 1.0e-3, 0, inf, false, true, "Pa s", "dynamic viscosity"},
           {"eta2_over_h2", KeyType::number, false, 0.0025, 0, 1, true, false, "1", "Morris regulariser eta^2/h^2 (eta = 0.1 h/2)"},
           {"wall_beta_max", KeyType::number, false, 3.0, 1, 100, false, false, "1", "cap on the no-slip velocity extrapolation factor (Morris 1997)"},
           {"body_force", KeyType::vec3, false, Json::array({0.0, 0.0, 0.0}), -inf, inf, true, true, "m/s^2", "body acceleration (gravity or driving force)"},
           {"rho_wall", KeyType::number, false, 0.0, 0, inf, false, true, "kg/m^3", "wall reference density; 0 means rho0"},
           {"bounce_back", KeyType::boolean, false, true, -inf, inf, true, true, "", "move fluid that penetrated a wall back out (Holmes et al. 2011; physics.md s4)"},
           {"bounce_back_beta", KeyType::number, false, 2.0, 0, 10, true, false, "1", "bounce-back distance factor beta: dd = beta dx (phi_s/0.5 - 1)"},
           {"bounce_back_velocity", KeyType::string, false, "remove_inward", -inf, inf, true, true, "", "velocity into the wall at a bounce-back: remove_inward drops it (the wall absorbs that momentum), keep leaves it (a position-only move; momentum untouched)", "remove_inward,keep"},
           {"walls_in_density", KeyType::boolean, false, true, -inf, inf, true, true, "", "walls enter the fluid density sum and carry an EOS pressure"},
           {"pair_force", KeyType::string, false, "literal_core", -inf, inf, true, true, "", "cohesion/adhesion pair-force profile (physics.md s3); acts only where s_ff or s_sf > 0. Default literal_core: the literal range-2h attraction plus a repulsive core of range h, the reading measured to hold drops and films (fracsph validate static-drop)", "none,literal,literal_core,repulsive_core,attractive_only,cosine"},
           {"pair_force_A", KeyType::number, false, nullptr, 0, inf, false, true, "1", "override A of F/s = A w(r/h1) - B w(r/h2)"},
           {"pair_force_B", KeyType::number, false, nullptr, 0, inf, false, true, "1", "override B"},
           {"pair_force_h1_over_h", KeyType::number, false, nullptr, 0, 4, true, false, "1", "override h1/h"},
           {"pair_force_h2_over_h", KeyType::number, false, nullptr, 0, 4, true, false, "1", "override h2/h"},
           {"s_ff", KeyType::number, false, 0.0, 0, inf, false, true, "N", "fluid-fluid pair-force strength"},
           {"s_sf", KeyType::number, false, 0.0, 0, inf, false, true, "N", "solid-fluid pair-force strength"},
           {"surface_tension_hint", KeyType::number, false, 0.0, 0, inf, false, true, "N/m", "sigma for the capillary time-step limit (0: off)"},
       }},
      {"domain",
       {
           {"lower", KeyType::vec3, true, nullptr, -inf, inf, true, true, "m", "lower corner of the domain"},
           {"upper", KeyType::vec3, true, nullptr, -inf, inf, true, true, "m", "upper corner of the domain"},
           {"periodic", KeyType::bool3, false, Json::array({false, false, false}), -inf, inf, true, true, "", "periodic axes"},
           {"outflow_lower", KeyType::bool3, false, Json::array({false, false, false}), -inf, inf, true, true, "", "per axis: fluid crossing the lower face leaves the simulation and is counted (Engine.outflow); unmarked faces of non-periodic axes are closed"},
           {"outflow_upper", KeyType::bool3, false, Json::array({false, false, false}), -inf, inf, true, true, "", "per axis: fluid crossing the upper face leaves the simulation and is counted"},
           {"symmetry_lower", KeyType::bool3, false, Json::array({false, false, false}), -inf, inf, true, true, "", "per axis: the lower face is a mirror plane (fluid and walls beyond it are mirror images; fluid crossing it is reflected back)"},
           {"symmetry_upper", KeyType::bool3, false, Json::array({false, false, false}), -inf, inf, true, true, "", "per axis: the upper face is a mirror plane"},
       }},
      {"time",
       {
           {"cfl", KeyType::number, false, 0.25, 0, 1, true, false, "1", "factor on the acoustic limit h_M/(c0+v_max)"},
           {"viscous_factor", KeyType::number, false, 0.0625, 0, 1, true, false, "1", "factor on the viscous limit h_M^2/nu"},
           {"dt", KeyType::number, false, nullptr, 0, inf, true, true, "s", "fixed time step (adaptive when absent)"},
           {"dt_max", KeyType::number, false, nullptr, 0, inf, true, true, "s", "upper bound on the adaptive step"},
           {"dt_min", KeyType::number, false, 1.0e-12, 0, inf, true, true, "s", "floor: a smaller step stops the run"},
           {"t_end", KeyType::number, false, nullptr, 0, inf, false, true, "s", "simulated end time"},
           {"steps", KeyType::integer, false, nullptr, 0, 1e15, false, false, "1", "number of steps (instead of t_end)"},
       }},
      {"neighbors",
       {
           {"skin_over_h", KeyType::number, false, 0.2, 0, 1, true, false, "1", "Verlet skin / h"},
           {"sort_every", KeyType::integer, false, 1, 0, 1e9, false, false, "1", "re-sort by cell every N list rebuilds (0: never)"},
           {"rebalance_threshold", KeyType::number, false, 1.10, 1, inf, false, true, "1", "MPI: re-cut the domain (RCB) at a list rebuild when max/mean rank work exceeds this"},
           {"watch_every_steps", KeyType::integer, false, 10, 1, 1e9, false, false, "1", "the pairing and agitation watches look at the fluid every this many steps"},
           {"collapse_distance_over_dx", KeyType::number, false, 0.25, 0, 1, false, true, "1", "pairing watch: a fluid particle whose nearest neighbour is closer than this many dx counts as collapsed (0: off)"},
           {"collapse_fraction", KeyType::number, false, 0.01, 0, 1, true, false, "1", "pairing watch: warn once when more than this fraction of the fluid has collapsed (checked every watch_every_steps steps)"},
           {"collapse_persist_steps", KeyType::integer, false, 200, 1, 1e9, false, false, "1", "pairing watch: act only when the fraction stayed above collapse_fraction for this many steps (checked every watch_every_steps steps; a lattice start's transient close passes last tens of steps)"},
           {"collapse_action", KeyType::string, false, "warn", -inf, inf, true, true, "", "pairing watch: warn (print once and go on) or stop (a FRACSPH-ERROR kind=collapse guard, with a dump)", "warn,stop"},
           {"agitation_limit", KeyType::number, false, 0.25, 0, inf, false, true, "1", "agitation watch (scenes with cohesion): act when the RMS velocity of particles relative to their neighbours' kernel mean exceeds this many particle-scale capillary speeds sqrt(sigma_pair/(rho0 dx)) (0: off)"},
           {"agitation_persist_steps", KeyType::integer, false, 1500, 1, 1e9, false, false, "1", "agitation watch: act only when it stayed above agitation_limit for this many steps (checked every watch_every_steps steps, on an exponential mean over ~20 checks; a drop thrown at a wall at 1 m/s stays above 0.25 for its first ~900 steps)"},
           {"agitation_action", KeyType::string, false, "warn", -inf, inf, true, true, "", "agitation watch: warn (print once and go on) or stop (a FRACSPH-ERROR kind=agitation guard, with a dump)", "warn,stop"},
       }},
      {"output",
       {
           {"directory", KeyType::string, false, "", -inf, inf, true, true, "", "output folder (empty: no output)"},
           {"dump_directory", KeyType::string, false, "", -inf, inf, true, true, "", "folder for guard dump files (empty: the output folder, else the working folder)"},
           {"every_time", KeyType::number, false, nullptr, 0, inf, true, true, "s", "frame interval in simulated time"},
           {"every_steps", KeyType::integer, false, nullptr, 1, 1e15, false, false, "1", "frame interval in steps"},
           {"progress_interval_s", KeyType::number, false, 5.0, 0, inf, true, true, "s", "wall seconds between progress lines"},
           {"checkpoint_every_steps", KeyType::integer, false, nullptr, 1, 1e15, false, false, "1", "write a restart checkpoint (OUT/checkpoints) every this many steps"},
           {"checkpoint_keep", KeyType::integer, false, 2, 1, 1000, false, false, "1", "newest checkpoints kept on disk"},
           {"quiet", KeyType::boolean, false, false, -inf, inf, true, true, "", "no progress lines"},
       }},
  };
  return s;
}

const std::vector<std::string> kTopKeys = {"format", "version", "physics", "domain", "time",
                                           "neighbors", "output", "particles"};

std::string range_text(const KeySpec& k) {
  std::ostringstream o;
  o << (k.lo_open ? "(" : "[") << k.lo << ", " << k.hi << (k.hi_open ? ")" : "]");
  return o.str();
}

std::string type_name(KeyType t) {
  switch (t) {
    case KeyType::number: return "a number";
    case KeyType::integer: return "an integer";
    case KeyType::boolean: return "true or false";
    case KeyType::vec3: return "a list of 3 numbers";
    case KeyType::bool3: return "a list of 3 booleans";
    case KeyType::string: return "a string";
  }
  return "?";
}

[[noreturn]] void fail(const std::string& key, const Json& value, const std::string& allowed,
                       const std::string& why) {
  std::string v = value.dump();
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
  throw CaseError(name, "", "", "unknown case section '" + name + "'" +
                                    (hint.empty() ? "" : "; did you mean '" + hint + "'?"));
}

/// Validates a section and returns it with defaults filled in.
Json complete_section(const SectionSpec& spec, const Json& given) {
  if (!given.is_object())
    fail(spec.name, given, "an object", "a case section must be a JSON object");
  std::vector<std::string> names;
  for (const auto& k : spec.keys) names.emplace_back(k.name);
  for (auto it = given.begin(); it != given.end(); ++it) {
    if (std::find(names.begin(), names.end(), it.key()) == names.end()) {
      std::string hint = did_you_mean(it.key(), names);
      throw CaseError(std::string(spec.name) + "." + it.key(), it.value().dump(), "",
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
                        "missing required case key '" + std::string(spec.name) + "." + k.name +
                            "' (" + k.doc + ", " + k.unit + ")");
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
    if (d < best_d) { best_d = d; best = k; }
  }
  std::size_t limit = std::max<std::size_t>(2, word.size() / 3);
  return best_d <= limit ? best : std::string();
}

void validate_section(const std::string& section, const Json& value) {
  complete_section(find_section(section), value);
}

Json case_schema() {
  Json out = Json::object();
  for (const auto& s : schema()) {
    Json keys = Json::object();
    for (const auto& k : s.keys) {
      keys[k.name] = {{"type", type_name(k.type)}, {"required", k.required},
                      {"default", k.default_value}, {"range", *k.choices ? std::string(k.choices) : range_text(k)},
                      {"unit", k.unit}, {"doc", k.doc}};
    }
    out[s.name] = keys;
  }
  return out;
}

Case parse_case(const Json& document) {
  if (!document.is_object()) throw CaseError("", document.dump(), "", "a case must be a JSON object");
  for (auto it = document.begin(); it != document.end(); ++it) {
    if (std::find(kTopKeys.begin(), kTopKeys.end(), it.key()) == kTopKeys.end()) {
      std::string hint = did_you_mean(it.key(), kTopKeys);
      throw CaseError(it.key(), it.value().dump(), "",
                      "unknown case key '" + it.key() + "'" +
                          (hint.empty() ? "" : "; did you mean '" + hint + "'?"));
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
      const std::string where = "case key 'domain." + name + "' = " + value + ": the " + side + " face of axis " +
                                std::string(1, "xyz"[a]);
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
  c.neighbors.rebalance_threshold = n["rebalance_threshold"];
  c.neighbors.watch_every_steps = n["watch_every_steps"].get<std::int64_t>();
  c.neighbors.collapse_distance_over_dx = n["collapse_distance_over_dx"];
  c.neighbors.collapse_fraction = n["collapse_fraction"];
  c.neighbors.collapse_stop = n["collapse_action"].get<std::string>() == "stop";
  c.neighbors.collapse_persist_steps = n["collapse_persist_steps"].get<std::int64_t>();
  c.neighbors.agitation_limit = n["agitation_limit"];
  c.neighbors.agitation_persist_steps = n["agitation_persist_steps"].get<std::int64_t>();
  c.neighbors.agitation_stop = n["agitation_action"].get<std::string>() == "stop";

  const Json& o = full["output"];
  c.output.directory = o["directory"];
  c.output.dump_directory = o["dump_directory"];
  if (o.contains("every_time")) c.output.every_time = o["every_time"].get<double>();
  if (o.contains("every_steps")) c.output.every_steps = o["every_steps"].get<std::int64_t>();
  if (c.output.every_time && c.output.every_steps)
    throw CaseError("output.every_steps", o["every_steps"].dump(), "either every_time or every_steps",
                    "give either output.every_time or output.every_steps, not both");
  c.output.progress_interval_s = o["progress_interval_s"];
  if (o.contains("checkpoint_every_steps")) c.output.checkpoint_every_steps = o["checkpoint_every_steps"].get<std::int64_t>();
  c.output.checkpoint_keep = o["checkpoint_keep"].get<int>();
  if (c.output.checkpoint_every_steps && c.output.directory.empty())
    throw CaseError("output.checkpoint_every_steps", std::to_string(*c.output.checkpoint_every_steps),
                    "an output.directory to write into",
                    "output.checkpoint_every_steps needs output.directory: checkpoints go to OUT/checkpoints");
  c.output.quiet = o["quiet"];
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
