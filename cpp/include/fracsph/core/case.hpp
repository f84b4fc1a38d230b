#pragma once
// The one case description. A case is a JSON document (this schema) plus the initial particles
// (an HDF5 file for the executable, arrays from Python). Python's Simulation.write_case writes
// it, fracsph-run reads it, and both hand it to the same Engine. Every key is validated here,
// once, for both front ends: unknown keys (with a "did you mean"), types and ranges, before
// anything is allocated or written.
#include <array>
#include <limits>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace fracsph {

using Json = nlohmann::json;
using Vec3d = std::array<double, 3>;

/// Physical parameters, SI units. physics.md sections 1, 2, 4 and 5.
struct PhysicsParams {
  double dx = 0.0;          ///< lattice spacing [m]; m = rho0 dx^3
  double h_over_dx = 3.42;  ///< kernel support h / dx; 40^(1/3) = 3.42 (physics.md s1)
  double rho0 = 1000.0;     ///< fluid EOS reference density [kg/m^3]
  double c0 = 0.0;          ///< artificial speed of sound [m/s]
  double gamma = 7.0;       ///< Tait exponent
  double p0 = 0.0;          ///< background pressure [Pa]
  /// Lower clamp on the EOS pressure [Pa]. A free surface without cohesion has a kernel-deficient
  /// summation density, so the Tait pressure there is about -B: a spurious tension that is not in
  /// the physics. A floor of 0 removes it in scenes without surface tension; leave it unset when
  /// cohesion is on (the pair force is balanced by negative pressure in the bulk).
  std::optional<double> pressure_floor;
  double mu = 1.0e-3;  ///< dynamic viscosity [Pa s]
  /// The walls' viscosity in the fluid-wall Morris term [Pa s]: the pair carries mu + wall_viscosity
  /// instead of 2 mu. Unset: mu (follows Engine::set_viscosity). Larger is a friction on the fluid
  /// within h of a wall: the dissipation of a moving contact line's viscous wedge (Cox-Voinov, a
  /// logarithm of macroscopic over molecular lengths) that a particle spacing of 0.1-0.5 mm cannot
  /// resolve, and without which drops slide down a vertical plate nearly in free fall
  /// (fracsph validate sliding-drop).
  std::optional<double> wall_viscosity;
  /// mu + the walls' viscosity: the fluid-wall pair's (mu_i + mu_j).
  /// Contact-line friction zeta [Pa s]: a force -zeta U_n per unit length of contact line moving
  /// at U_n over a wall (physics/contact_line_friction.hpp). 0: off.
  double contact_line_friction = 0.0;
  /// Monaghan's (2000) artificial stress eps against the tensile instability of fluid under
  /// tension (physics/pressure_viscosity.hpp). 0: off.
  double artificial_stress = 0.0;
  /// Particle shifting coefficient A (physics/particle_shifting.hpp):
  /// delta r = -A h |u| dt sum V_j [1 + R (W/W(dx))^4] grad W, with a free-surface treatment. 0: off.
  double particle_shifting = 0.0;
  double fluid_wall_viscosity_sum() const { return mu + (wall_viscosity ? *wall_viscosity : mu); }
  /// Morris regulariser eta^2 / h^2. Morris et al. (1997) take eta = 0.1 h_M with h_M their
  /// smoothing length; for this kernel h_M = h/2 (as in the time-step limits), so 0.01/4.
  double eta2_over_h2 = 0.0025;
  /// Cap on the no-slip extrapolation factor beta = 1 + d_wall/d_fluid (Morris 1997 use 1.5;
  /// 3 measured closer on Poiseuille, see the validation report).
  double wall_beta_max = 3.0;
  Vec3d body_force{0.0, 0.0, 0.0};         ///< body acceleration (gravity or driving force) [m/s^2]
  double rho_wall = 0.0;                   ///< wall reference density [kg/m^3]; 0 means rho0
  bool walls_in_density = true;            ///< walls enter the fluid density sum and carry an EOS pressure
  bool bounce_back = true;                 ///< move fluid that penetrated a wall back out (physics.md s4)
  double bounce_back_beta = 2.0;           ///< dd = beta dx (phi_s / 0.5 - 1)
  bool bounce_back_keep_velocity = false;  ///< true: position-only move (momentum untouched)
  double surface_tension_hint = 0.0;       ///< sigma [N/m] used only by the capillary dt limit
  /// Pair force (physics.md s3): "none", "literal" (physics.md's reading, range 2h),
  /// "literal_core" (the same plus a repulsive core of range h; the default, because the literal
  /// reading alone lets drops pair: fracsph validate static-drop), "repulsive_core",
  /// "attractive_only" (both range h) or "cosine" (Tartakovsky & Meakin 2005, range h).
  /// Acts only where s_ff or s_sf > 0.
  std::string pair_force = "literal_core";
  /// Overrides of the profile's A, B, h1/h, h2/h (F/s = A w(r/h1) - B w(r/h2)).
  std::optional<double> pair_force_A, pair_force_B, pair_force_h1, pair_force_h2;
  /// The short repulsive core: F/s += C w(r / (a3 h)), C = pair_force_core (0: off),
  /// a3 = pair_force_core_h (physics/pair_force_tartakovsky.hpp).
  double pair_force_core = 0.0, pair_force_core_h = 0.175;
  double s_ff = 0.0;  ///< fluid-fluid strength [N]
  double s_sf = 0.0;  ///< solid-fluid strength [N]

  double h() const { return h_over_dx * dx; }
  double wall_rho0() const { return rho_wall > 0.0 ? rho_wall : rho0; }
};

struct DomainParams {
  Vec3d lower{0, 0, 0};
  Vec3d upper{0, 0, 0};
  std::array<bool, 3> periodic{false, false, false};
  /// Outflow faces: fluid that crosses the lower (upper) face of an axis marked here leaves the
  /// simulation, and its mass is counted per face (Engine::outflow: the "digital scale" below a
  /// fracture). A face not marked, on an axis not periodic, is closed: fluid crossing it stops
  /// the run (a left-domain guard). An axis cannot be periodic and have an outflow face.
  std::array<bool, 3> outflow_lower{false, false, false};
  std::array<bool, 3> outflow_upper{false, false, false};
  /// Symmetry faces: the lower (upper) face of an axis marked here is a mirror plane. The fluid
  /// and walls beyond it are the mirror images of those inside (ghosts whose position and every
  /// vector field are reflected), and fluid that crosses it is reflected back. A quarter of an
  /// axisymmetric scene then stands for the whole at a quarter of the cost. Not on a periodic
  /// axis, not on an outflow face.
  std::array<bool, 3> symmetry_lower{false, false, false};
  std::array<bool, 3> symmetry_upper{false, false, false};
  bool has_symmetry() const {
    for (int a = 0; a < 3; ++a)
      if (symmetry_lower[a] || symmetry_upper[a]) return true;
    return false;
  }
  bool has_outflow() const {
    for (int a = 0; a < 3; ++a)
      if (outflow_lower[a] || outflow_upper[a]) return true;
    return false;
  }
  Vec3d length() const { return {upper[0] - lower[0], upper[1] - lower[1], upper[2] - lower[2]}; }
};

struct TimeParams {
  double cfl = 0.25;  ///< factor on the acoustic limit h_M / (c0 + v_max)
  /// Factor on the viscous limit h_M^2 / nu. physics.md's 0.125 went unstable in Poiseuille flow
  /// at 40 particles across (the no-slip extrapolation raises the wall's effective viscosity up
  /// to wall_beta_max times); 0.0625 was stable at every resolution measured.
  double viscous_factor = 0.0625;
  std::optional<double> dt;           ///< fixed time step [s]; adaptive if absent
  std::optional<double> dt_max;       ///< upper bound on the adaptive step [s]
  double dt_min = 1.0e-12;            ///< floor: a step below it stops the run [s]
  std::optional<double> t_end;        ///< simulated end time [s]
  std::optional<std::int64_t> steps;  ///< number of steps (alternative to t_end)
};

struct NeighborParams {
  double skin_over_h = 0.2;  ///< Verlet skin / h; list rebuilt when a particle moved skin/2
  int sort_every = 1;        ///< re-sort particles by cell every N list rebuilds (0: never)
  /// Reproducible mode: full neighbour lists in canonical (id) order, each particle summing its
  /// own pairs, so a run is bitwise the same on any rank and thread count (neighbor_list.hpp).
  bool reproducible = false;
  /// Domain decomposition (MPI): at a list rebuild, the RCB cuts are recomputed when the work of
  /// the busiest rank exceeds this many times the mean (fluid plus walls within reach of fluid).
  double rebalance_threshold = 1.10;
  /// The pairing, agitation and Mach watches look at the fluid every this many steps.
  std::int64_t watch_every_steps = 10;
  /// The pairing watch (every watch_every_steps steps): when more than `collapse_fraction` of the fluid has its
  /// nearest neighbour closer than `collapse_distance_over_dx` dx, a warning is printed once (the
  /// pairing of a pair force against a stiff EOS looks like this; so do hard-stirred flows), or,
  /// with collapse_action "stop", the run stops (a guard: kind "collapse").
  double collapse_distance_over_dx = 0.25;
  double collapse_fraction = 0.01;
  /// collapse_action "stop": the watch is a guard (kind "collapse") instead of a warning.
  bool collapse_stop = false;
  /// ... and only once the fraction has stayed above the limit for this many steps: a lattice
  /// start breathes through close passes (8-17 % of a c0 = 4 drop under 0.25 dx for a few steps,
  /// measured) that a paired arrangement never leaves.
  std::int64_t collapse_persist_steps = 200;
  /// The agitation watch (every watch_every_steps steps, scenes with cohesion): u' is the mass-weighted RMS of
  /// each fluid particle's velocity relative to the kernel (Shepard) mean of its neighbours',
  /// measured against the particle-scale capillary speed u_c = sqrt(sigma_pair / (rho0 dx))
  /// (sigma_pair: the start-up estimate). A drop whose arrangement boils instead of pairing (a
  /// stiff EOS against a short kernel) has no lasting close pairs for the pairing watch to see.
  /// When u'/u_c (an exponential mean over ~20 checks) stays above `agitation_limit` for
  /// `agitation_persist_steps`, a warning is
  /// printed once, or, with agitation_action "stop", the run stops (a guard: kind "agitation").
  /// Measured u'/u_c (fracsph validate stability's drops, 5 spacings): at rest 0.03 (h = 3.42
  /// dx) and 0.04-0.07 (h = 2.4 dx); boiling (c0 = 20 m/s, h = 2.4 dx) 0.30 for good; paired
  /// (c0 = 20, h = 3.42) 0.56; a 0.1 mL drop thrown at a wall at 1 m/s 0.52-0.64 at impact,
  /// above 0.25 for its first 700 steps (its ~200-step mean for 900), 0.11 after 2000.
  double agitation_limit = 0.25;
  std::int64_t agitation_persist_steps = 1500;
  bool agitation_stop = false;
  /// The Mach watch (every watch_every_steps steps): Ma = max |v| / c0 over the fluid. The
  /// weakly compressible model holds |d rho| / rho ~ Ma^2 (Monaghan 1994): Ma = 0.3 is ~9 %,
  /// three times the paper's 3 % (Kordilla et al. 2016, Sec. 2). When Ma stays above
  /// `mach_warn` for `mach_persist_steps` steps a warning is printed once; above `mach_limit`
  /// the run stops (a guard: kind "mach"). 0 turns either off.
  double mach_warn = 0.3;
  double mach_limit = 1.0;
  std::int64_t mach_persist_steps = 50;
};

struct OutputParams {
  std::string directory;             ///< empty: no output
  std::string dump_directory;        ///< guard dumps; empty: directory, else the working folder
  std::optional<double> every_time;  ///< write a frame every this many simulated seconds
  std::optional<std::int64_t> every_steps;
  double progress_interval_s = 5.0;  ///< wall seconds between progress lines
  bool quiet = false;
  std::optional<std::int64_t> checkpoint_every_steps;  ///< restart checkpoints in OUT/checkpoints
  int checkpoint_keep = 2;                             ///< newest checkpoints kept
  std::optional<double> scale_every;                   ///< digital scale: a row every this many simulated seconds
  double scale_resolution_ml = 0.1;                    ///< its reading resolution (0: exact)
};

/// A source of fluid (case key "inlets", a list; engine/inlets.hpp). Particles enter at sites
/// on the source, with velocity `speed` along `direction`, as long as no fluid is closer than
/// min_spacing_over_dx dx; the mass due (rho0 Q (t - start), times the optional rate noise) that
/// could not enter yet waits as a backlog.
struct InletParams {
  enum class Kind { tube, area };
  Kind kind = Kind::tube;
  Vec3d center{0, 0, 0};                 ///< tube: centre of the emission disc; area: centre of the source [m]
  Vec3d direction{0, 0, -1};             ///< unit vector (normalised by parse_case): where the fluid goes
  double inner_diameter = 1.5e-3;        ///< tube [m]: emission sites lie within inner_diameter/2 - dx/2
  double drive_length = 0;               ///< tube [m]: fluid in the bore this far ahead of the disc moves at `speed`
  Vec3d edge1{0, 0, 0}, edge2{0, 0, 0};  ///< area: its two edges [m] (edge2 = 0: a line source)
  double flow_rate = 0;                  ///< volume flow rate [m^3/s] (rho0 Q is the mass rate)
  std::optional<double> speed;           ///< emission speed [m/s]; default: Q over the sites' cross-section
  double start = 0, stop = std::numeric_limits<double>::infinity();  ///< [s]
  std::uint64_t seed = 0;              ///< for the jitter, the rate noise and the area source's positions
  double rate_noise = 0;               ///< relative standard deviation of the flow rate (0: steady)
  double rate_noise_time = 0.1;        ///< its correlation time [s]
  double position_jitter_over_dx = 0;  ///< tube: random in-plane offset of each emission, in dx
  double min_spacing_over_dx = 0.8;    ///< no emission where fluid is closer than this many dx
};

struct Case {
  PhysicsParams physics;
  DomainParams domain;
  TimeParams time;
  NeighborParams neighbors;
  OutputParams output;
  std::vector<InletParams> inlets;
  std::string particles_file;  ///< initial particles (HDF5), relative to the case file
  Json source;                 ///< the validated document, stored in every output file
};

/// Parses and validates a whole case document. Throws CaseError naming key, value and range.
Case parse_case(const Json& document);
/// Validates one section ("physics", "domain", "time", "neighbors", "output") alone.
void validate_section(const std::string& section, const Json& value);
/// The schema as JSON (keys, types, ranges, defaults, units, docs): for Python and the docs.
Json case_schema();
/// Closest known name by edit distance, or "" when nothing is close.
std::string did_you_mean(const std::string& word, const std::vector<std::string>& known);

inline constexpr int kCaseFormatVersion = 1;

}  // namespace fracsph
