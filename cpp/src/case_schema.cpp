// The case schema: one row per key (name, type, required, default, range, open ends, unit, doc,
// choices). Adding a key here is the only step for Python to accept it (fracsph.config reads the
// schema); parse_case (case.cpp) copies it into the typed Case.
#include "case_schema.hpp"

#include <sstream>

namespace fracsph::schema_table {

const std::vector<SectionSpec>& schema() {
  static const std::vector<SectionSpec> s = {
      {"physics",
       {
           {"dx", KeyType::number, true, nullptr, 0, inf, true, true, "m",
            "lattice spacing; particle mass m = rho dx^3"},
           {"h_over_dx", KeyType::number, false, 3.42, 1, 5, true, false, "1", "kernel support h / dx (physics.md s1)"},
           {"rho0", KeyType::number, true, nullptr, 0, inf, true, true, "kg/m^3", "fluid EOS reference density"},
           {"c0", KeyType::number, true, nullptr, 0, inf, true, true, "m/s", "artificial speed of sound"},
           {"gamma", KeyType::number, false, 7.0, 1, 20, false, false, "1", "Tait exponent"},
           {"p0", KeyType::number, false, 0.0, -inf, inf, true, true, "Pa", "background pressure"},
           {"pressure_floor", KeyType::number, false, nullptr, -inf, inf, true, true, "Pa",
            "clamp EOS pressure from below (unset: no clamp)"},
           {"mu", KeyType::number, false, 1.0e-3, 0, inf, false, true, "Pa s", "dynamic viscosity"},
           {"wall_viscosity", KeyType::number, false, nullptr, 0, inf, false, true, "Pa s",
            "the walls' viscosity in the fluid-wall Morris term, (mu + wall_viscosity) in place of 2 mu: a friction on "
            "fluid within h of a wall, for the contact-line dissipation dx cannot resolve (unset: mu)"},
           {"contact_line_friction", KeyType::number, false, 0.0, 0, inf, false, true, "Pa s",
            "contact-line friction zeta: a force -zeta U_n per unit length on a contact line moving at U_n over a "
            "wall, for the dissipation of the viscous wedge and the wall's roughness dx cannot resolve "
            "(docs/physics.md s4b; 0: off)"},
           {"artificial_stress", KeyType::number, false, 0.0, 0, 1, false, false, "1",
            "Monaghan's (2000) artificial stress eps: pairs in tension (P < 0) get a short-range repulsion eps "
            "|P|/rho^2 (W(r)/W(dx))^4 in the pressure term, against the tensile (pairing) instability of a stiff EOS "
            "(docs/physics.md s2; Monaghan uses 0.2; 0: off)"},
           {"particle_shifting", KeyType::number, false, 0.0, 0, 10, false, false, "1",
            "particle shifting coefficient A (Skillen et al. 2013 with the delta+-SPH weight of Sun et al. 2017): each "
            "step moves a particle by -A h |u| dt sum_j V_j [1 + 0.2 (W/W(dx))^4] grad W, away from crowding, along "
            "the surface only at a free surface (Lind et al. 2012), at most 0.02 dx a step; against pairing and "
            "anisotropic clumping (docs/physics.md s5b; 0: off)"},
           {"eta2_over_h2", KeyType::number, false, 0.0025, 0, 1, true, false, "1",
            "Morris regulariser eta^2/h^2 (eta = 0.1 h/2)"},
           {"wall_beta_max", KeyType::number, false, 3.0, 1, 100, false, false, "1",
            "cap on the no-slip velocity extrapolation factor (Morris 1997)"},
           {"body_force", KeyType::vec3, false, Json::array({0.0, 0.0, 0.0}), -inf, inf, true, true, "m/s^2",
            "body acceleration (gravity or driving force)"},
           {"rho_wall", KeyType::number, false, 0.0, 0, inf, false, true, "kg/m^3",
            "wall reference density; 0 means rho0"},
           {"bounce_back", KeyType::boolean, false, true, -inf, inf, true, true, "",
            "move fluid that penetrated a wall back out (Holmes et al. 2011; physics.md s4)"},
           {"bounce_back_beta", KeyType::number, false, 2.0, 0, 10, true, false, "1",
            "bounce-back distance factor beta: dd = beta dx (phi_s/0.5 - 1)"},
           {"bounce_back_velocity", KeyType::string, false, "remove_inward", -inf, inf, true, true, "",
            "velocity into the wall at a bounce-back: remove_inward drops it (the wall absorbs that momentum), keep "
            "leaves it (a position-only move; momentum untouched)",
            "remove_inward,keep"},
           {"walls_in_density", KeyType::boolean, false, true, -inf, inf, true, true, "",
            "walls enter the fluid density sum and carry an EOS pressure"},
           {"pair_force", KeyType::string, false, "literal_core", -inf, inf, true, true, "",
            "cohesion/adhesion pair-force profile (physics.md s3); acts only where s_ff or s_sf > 0. Default "
            "literal_core: the literal range-2h attraction plus a repulsive core of range h, the reading measured to "
            "hold drops and films (fracsph validate static-drop)",
            "none,literal,literal_core,repulsive_core,attractive_only,cosine"},
           {"pair_force_A", KeyType::number, false, nullptr, 0, inf, false, true, "1",
            "override A of F/s = A w(r/h1) - B w(r/h2)"},
           {"pair_force_B", KeyType::number, false, nullptr, 0, inf, false, true, "1", "override B"},
           {"pair_force_h1_over_h", KeyType::number, false, nullptr, 0, 4, true, false, "1", "override h1/h"},
           {"pair_force_h2_over_h", KeyType::number, false, nullptr, 0, 4, true, false, "1", "override h2/h"},
           {"pair_force_core", KeyType::number, false, 0.0, 0, inf, false, true, "1",
            "C of a short repulsive core added to the profile, F/s += C w(r/(a3 h)) (0: off; physics.md s3c)"},
           {"pair_force_core_over_h", KeyType::number, false, 0.175, 0, 1, true, false, "1",
            "a3, the short core's range over h (0.175 h = 0.6 dx at h = 3.42 dx: inside the shell of "
            "nearest neighbours)"},
           {"s_ff", KeyType::number, false, 0.0, 0, inf, false, true, "N", "fluid-fluid pair-force strength"},
           {"s_sf", KeyType::number, false, 0.0, 0, inf, false, true, "N", "solid-fluid pair-force strength"},
           {"surface_tension_hint", KeyType::number, false, 0.0, 0, inf, false, true, "N/m",
            "sigma for the capillary time-step limit (0: off)"},
       }},
      {"domain",
       {
           {"lower", KeyType::vec3, true, nullptr, -inf, inf, true, true, "m", "lower corner of the domain"},
           {"upper", KeyType::vec3, true, nullptr, -inf, inf, true, true, "m", "upper corner of the domain"},
           {"periodic", KeyType::bool3, false, Json::array({false, false, false}), -inf, inf, true, true, "",
            "periodic axes"},
           {"outflow_lower", KeyType::bool3, false, Json::array({false, false, false}), -inf, inf, true, true, "",
            "per axis: fluid crossing the lower face leaves the simulation and is counted (Engine.outflow); unmarked "
            "faces of non-periodic axes are closed"},
           {"outflow_upper", KeyType::bool3, false, Json::array({false, false, false}), -inf, inf, true, true, "",
            "per axis: fluid crossing the upper face leaves the simulation and is counted"},
           {"symmetry_lower", KeyType::bool3, false, Json::array({false, false, false}), -inf, inf, true, true, "",
            "per axis: the lower face is a mirror plane (fluid and walls beyond it are mirror images; fluid crossing "
            "it is reflected back)"},
           {"symmetry_upper", KeyType::bool3, false, Json::array({false, false, false}), -inf, inf, true, true, "",
            "per axis: the upper face is a mirror plane"},
       }},
      {"time",
       {
           {"cfl", KeyType::number, false, 0.25, 0, 1, true, false, "1", "factor on the acoustic limit h_M/(c0+v_max)"},
           {"viscous_factor", KeyType::number, false, 0.0625, 0, 1, true, false, "1",
            "factor on the viscous limit h_M^2/nu"},
           {"dt", KeyType::number, false, nullptr, 0, inf, true, true, "s", "fixed time step (adaptive when absent)"},
           {"dt_max", KeyType::number, false, nullptr, 0, inf, true, true, "s", "upper bound on the adaptive step"},
           {"dt_min", KeyType::number, false, 1.0e-12, 0, inf, true, true, "s", "floor: a smaller step stops the run"},
           {"t_end", KeyType::number, false, nullptr, 0, inf, false, true, "s", "simulated end time"},
           {"steps", KeyType::integer, false, nullptr, 0, 1e15, false, false, "1",
            "number of steps (instead of t_end)"},
       }},
      {"neighbors",
       {
           {"skin_over_h", KeyType::number, false, 0.2, 0, 1, true, false, "1", "Verlet skin / h"},
           {"sort_every", KeyType::integer, false, 1, 0, 1e9, false, false, "1",
            "re-sort by cell every N list rebuilds (0: never)"},
           {"reproducible", KeyType::boolean, false, false, -inf, inf, true, true, "",
            "bitwise-identical results on any rank and thread count: every particle sums its own neighbours in "
            "the order of their ids (full lists; about 1.5-2 times the pair work of the default half lists)"},
           {"rebalance_threshold", KeyType::number, false, 1.10, 1, inf, false, true, "1",
            "MPI: re-cut the domain (RCB) at a list rebuild when max/mean rank work exceeds this"},
           {"watch_every_steps", KeyType::integer, false, 10, 1, 1e9, false, false, "1",
            "the pairing, agitation and Mach watches look at the fluid every this many steps"},
           {"collapse_distance_over_dx", KeyType::number, false, 0.25, 0, 1, false, true, "1",
            "pairing watch: a fluid particle whose nearest neighbour is closer than this many dx counts as collapsed "
            "(0: off)"},
           {"collapse_fraction", KeyType::number, false, 0.01, 0, 1, true, false, "1",
            "pairing watch: warn once when more than this fraction of the fluid has collapsed (checked every "
            "watch_every_steps steps)"},
           {"collapse_persist_steps", KeyType::integer, false, 200, 1, 1e9, false, false, "1",
            "pairing watch: act only when the fraction stayed above collapse_fraction for this many steps (checked "
            "every watch_every_steps steps; a lattice start's transient close passes last tens of steps)"},
           {"collapse_action", KeyType::string, false, "warn", -inf, inf, true, true, "",
            "pairing watch: warn (print once and go on) or stop (a FRACSPH-ERROR kind=collapse guard, with a dump)",
            "warn,stop"},
           {"agitation_limit", KeyType::number, false, 0.25, 0, inf, false, true, "1",
            "agitation watch (scenes with cohesion): act when the RMS velocity of particles relative to their "
            "neighbours' kernel mean exceeds this many particle-scale capillary speeds sqrt(sigma_pair/(rho0 dx)) (0: "
            "off)"},
           {"agitation_persist_steps", KeyType::integer, false, 1500, 1, 1e9, false, false, "1",
            "agitation watch: act only when it stayed above agitation_limit for this many steps, and not while "
            "it is below 0.7 of its largest value of the last this many steps (a dying ring, as a lattice start at "
            "a stiff c0, waits; checked every watch_every_steps steps, on an exponential mean over ~20 checks; a "
            "drop thrown at a wall at 1 m/s stays above 0.25 for its first ~900 steps)"},
           {"agitation_action", KeyType::string, false, "warn", -inf, inf, true, true, "",
            "agitation watch: warn (print once and go on) or stop (a FRACSPH-ERROR kind=agitation guard, with a dump)",
            "warn,stop"},
           {"mach_warn", KeyType::number, false, 0.3, 0, inf, false, true, "1",
            "Mach watch: warn once when the fastest fluid particle has moved faster than this fraction of c0 for "
            "mach_persist_steps steps (a weakly compressible fluid's density error grows as Ma^2: 0.3 is ~9 %; 0: "
            "off)"},
           {"mach_limit", KeyType::number, false, 1.0, 0, inf, false, true, "1",
            "Mach guard: stop the run (a FRACSPH-ERROR kind=mach, with a dump) when the fastest fluid particle has "
            "moved faster than this fraction of c0 for mach_persist_steps steps (0: off)"},
           {"mach_persist_steps", KeyType::integer, false, 50, 1, 1e9, false, false, "1",
            "Mach watch and guard: act only when the fastest fluid stayed over the limit for this many steps (checked "
            "every watch_every_steps steps; a single splash particle passes)"},
       }},
      {"output",
       {
           {"directory", KeyType::string, false, "", -inf, inf, true, true, "", "output folder (empty: no output)"},
           {"dump_directory", KeyType::string, false, "", -inf, inf, true, true, "",
            "folder for guard dump files (empty: the output folder, else the working folder)"},
           {"every_time", KeyType::number, false, nullptr, 0, inf, true, true, "s", "frame interval in simulated time"},
           {"every_steps", KeyType::integer, false, nullptr, 1, 1e15, false, false, "1", "frame interval in steps"},
           {"progress_interval_s", KeyType::number, false, 5.0, 0, inf, true, true, "s",
            "wall seconds between progress lines"},
           {"checkpoint_every_steps", KeyType::integer, false, nullptr, 1, 1e15, false, false, "1",
            "write a restart checkpoint (OUT/checkpoints) every this many steps"},
           {"scale_every", KeyType::number, false, nullptr, 0, inf, true, true, "s",
            "the digital scale: every this many simulated seconds, a row of OUT/scale.csv (and Simulation.scale) with "
            "the mass that left through the outflow faces, exact and as a balance of scale_resolution_ml reads it, the "
            "injected mass, the fluid in the scene and the balance's error (absent: no scale)"},
           {"scale_resolution_ml", KeyType::number, false, 0.1, 0, inf, false, true, "mL",
            "the digital scale's reading resolution (the lab's 0.1 mL; 0: exact); volume = mass / rho0"},
           {"checkpoint_keep", KeyType::integer, false, 2, 1, 1000, false, false, "1",
            "newest checkpoints kept on disk"},
           {"quiet", KeyType::boolean, false, false, -inf, inf, true, true, "", "no progress lines"},
       }},
  };
  return s;
}

const SectionSpec& inlet_spec() {
  static const SectionSpec spec{
      "inlet",
      {
          {"kind", KeyType::string, true, nullptr, -inf, inf, true, true, "",
           "tube: a disc of emission sites across a tube's bore (the lab's 1.5 mm tube); area: positions drawn at "
           "random on a parallelogram or a line (the lab's sponge)",
           "tube,area"},
          {"center", KeyType::vec3, true, nullptr, -inf, inf, true, true, "m",
           "tube: centre of the emission disc; area: centre of the source"},
          {"direction", KeyType::vec3, true, nullptr, -inf, inf, true, true, "1",
           "where the fluid goes (normalised; not zero)"},
          {"inner_diameter", KeyType::number, false, 1.5e-3, 0, inf, true, true, "m",
           "tube: bore diameter; emission sites lie within inner_diameter/2 - dx/2 of the axis; at least 2 dx"},
          {"drive_length", KeyType::number, false, 0.0, 0, inf, false, true, "m",
           "tube: fluid in the bore from the emission disc to this far ahead of it moves at the emission speed (a "
           "syringe's plug flow: Q leaves the mouth whatever hangs on it); Simulation.add_tube_inlet sets it to reach "
           "the mouth"},
          {"edge1", KeyType::vec3, false, Json::array({0.0, 0.0, 0.0}), -inf, inf, true, true, "m",
           "area: first edge of the source (centred on center)"},
          {"edge2", KeyType::vec3, false, Json::array({0.0, 0.0, 0.0}), -inf, inf, true, true, "m",
           "area: second edge (zero: a line source along edge1)"},
          {"flow_rate", KeyType::number, true, nullptr, 0, inf, true, true, "m^3/s",
           "volume flow rate Q; the mass rate is rho0 Q"},
          {"speed", KeyType::number, false, nullptr, 0, inf, true, true, "m/s",
           "emission speed along direction; default Q over the source's cross-section (tube: its sites' n dx^2; area: "
           "|edge1 x edge2|, a line |edge1| dx)"},
          {"start", KeyType::number, false, 0.0, 0, inf, false, true, "s", "time the flow starts"},
          {"stop", KeyType::number, false, nullptr, 0, inf, true, true, "s", "time the flow stops (absent: never)"},
          {"seed", KeyType::integer, false, 0, 0, 9e15, false, false, "1",
           "seed of the jitter, the rate noise and the area source's positions (the same seed: the same particles on "
           "any rank count)"},
          {"rate_noise", KeyType::number, false, 0.0, 0, 1, false, false, "1",
           "relative standard deviation of the flow rate (the lab's environmental noise; 0: steady)"},
          {"rate_noise_time", KeyType::number, false, 0.1, 0, inf, true, true, "s",
           "correlation time of the rate noise"},
          {"position_jitter_over_dx", KeyType::number, false, 0.0, 0, 0.25, false, false, "1",
           "tube: random in-plane offset of each emitted particle, up to this many dx along each axis (an area "
           "source refuses it: its positions are random draws already)"},
          {"min_spacing_over_dx", KeyType::number, false, 0.8, 0, 1, true, false, "1",
           "a particle is emitted only where no fluid (and, for an area source, no wall) is closer than this many dx"},
      }};
  return spec;
}

std::string range_text(const KeySpec& k) {
  std::ostringstream o;
  o << (k.lo_open ? "(" : "[") << k.lo << ", " << k.hi << (k.hi_open ? ")" : "]");
  return o.str();
}

std::string type_name(KeyType t) {
  switch (t) {
    case KeyType::number:
      return "a number";
    case KeyType::integer:
      return "an integer";
    case KeyType::boolean:
      return "true or false";
    case KeyType::vec3:
      return "a list of 3 numbers";
    case KeyType::bool3:
      return "a list of 3 booleans";
    case KeyType::string:
      return "a string";
  }
  return "?";
}

/// One key's entry in the published schema.
static Json key_doc(const KeySpec& k) {
  return {{"type", type_name(k.type)},
          {"required", k.required},
          {"default", k.default_value},
          {"range", *k.choices ? std::string(k.choices) : range_text(k)},
          {"unit", k.unit},
          {"doc", k.doc}};
}

}  // namespace fracsph::schema_table

namespace fracsph {

Json case_schema() {
  using namespace schema_table;
  Json out = Json::object();
  for (const auto& s : schema()) {
    Json keys = Json::object();
    for (const auto& k : s.keys) keys[k.name] = key_doc(k);
    out[s.name] = keys;
  }
  Json inlet = Json::object();  // one entry of the "inlets" list
  for (const auto& k : inlet_spec().keys) inlet[k.name] = key_doc(k);
  out["inlet"] = inlet;
  return out;
}

}  // namespace fracsph
