#pragma once
// Structure-of-arrays particle store with a field table.
//
// Layout: [0, n_owned) are the particles this rank owns; [n_owned, size()) are ghosts: first the
// periodic and mirror images of this rank's own particles, then copies received from other ranks
// (MPI). A local ghost remembers its source (a local index) and the ImageMap that takes the
// source to it, so "forward" (owner -> ghost) is a copy through the map; a remote ghost's source
// is kRemoteGhost and the Halo (parallel/halo.hpp) forwards it by message.
// The field table says, per field, when it is refreshed on the ghosts (after the drift, after the
// density pass, or only when the ghosts are made), whether it is written to output frames and
// whether to checkpoints. Resize, permute, remove, the ghost refresh (local and by message), the
// frames and the checkpoints all go through it, so a new field cannot be forgotten by one of them.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace fracsph {

enum class Kind : std::uint8_t { fluid = 0, wall = 1 };

/// Where an image (a ghost) of a particle lies: per axis, x' = sign x + shift. A periodic image
/// has sign +1 and shift k L; the image in a mirror plane at c (domain.symmetry_lower/upper) has
/// sign -1 and shift 2c. Every vector field (velocity, acceleration, wall normal: the fields of 3
/// components) is reflected with the position, v' = sign v, so a mirror image moves as the mirror
/// image of its source.
struct ImageMap {
  std::array<double, 3> shift{0.0, 0.0, 0.0};
  std::array<double, 3> sign{1.0, 1.0, 1.0};
  static ImageMap shifted(const std::array<double, 3>& by) { return {by, {1.0, 1.0, 1.0}}; }
  double position(int axis, double x) const { return sign[axis] * x + shift[axis]; }
  /// This map followed by `outer` (the image of an image: corner images).
  ImageMap then(const ImageMap& outer) const {
    ImageMap m;
    for (int a = 0; a < 3; ++a) {
      m.sign[a] = outer.sign[a] * sign[a];
      m.shift[a] = outer.sign[a] * shift[a] + outer.shift[a];
    }
    return m;
  }
};

class ParticleStore {
public:
  enum Flag : unsigned {
    kForwardKinematics = 1u,  ///< refreshed on the ghosts after every drift (Engine::step)
    kForwardDensity = 2u,     ///< refreshed on the ghosts after every density pass
    kOutput = 4u,             ///< written to output frames
    kCheckpoint = 8u,         ///< written to restart checkpoints and restored from them
    kWallOutput = 16u,        ///< written to the walls file (walls.h5), not to the fluid's frames
    kAllFields = 31u,
  };

  struct RealField {
    const char* name;
    int components;
    std::vector<double> ParticleStore::* comp[3];
    unsigned flags;
    /// The value of component c in the image `im` of a particle whose value is v: a position is
    /// mapped (sign and shift), every other vector reflected (sign), a scalar copied.
    double mapped(const ImageMap& im, int c, double v) const {
      if (components == 1) return v;
      return comp[0] == &ParticleStore::x ? im.position(c, v) : im.sign[c] * v;
    }
  };

  // Owned state.
  std::vector<double> x, y, z;        // position [m]
  std::vector<double> vx, vy, vz;     // velocity [m/s]
  std::vector<double> vex, vey, vez;  // extrapolated velocity v + dt a (viscous terms) [m/s]
  std::vector<double> ax, ay, az;     // acceleration [m/s^2]
  std::vector<double> rho;            // density [kg/m^3]
  std::vector<double> p;              // pressure [Pa]
  std::vector<double> inv_rho;        // 1/rho, and P/rho^2: per-particle factors of the force
  std::vector<double> p_over_rho2;    // pass, computed once per step instead of once per pair
  std::vector<double> m;              // mass [kg]
  std::vector<double> nx, ny, nz;     // wall surface normal, into the fluid (walls; 0 for fluid)
  std::vector<double> depth;          // wall particle's distance behind the wall surface [m]
  std::vector<double> s_sf;           // wall particle's solid-fluid pair-force strength [N] (0 for fluid)
  std::vector<std::uint64_t> id;      // unique, never reused
  std::vector<std::uint8_t> kind;     // Kind

  // Ghost bookkeeping, indexed by (i - n_owned).
  std::vector<std::uint32_t> ghost_source;
  std::vector<ImageMap> ghost_map;  // source -> ghost

  static const std::vector<RealField>& real_fields();
  /// ghost_source of a ghost received from another rank.
  static constexpr std::uint32_t kRemoteGhost = 0xFFFFFFFFu;
  /// Doubles per particle in a packed record: every real field, then id (bit copy) and kind.
  static std::size_t packed_size();
  /// Appends particle i (owned or ghost) to `out` as a packed record, mapped by `image`.
  void pack(std::size_t i, const ImageMap& image, std::vector<double>& out) const;
  /// Appends a packed record as an owned particle (no ghosts may be present) or as a remote ghost.
  void append_packed(const double* record, bool as_ghost);

  std::size_t size() const { return x.size(); }
  std::size_t n_owned() const { return n_owned_; }
  std::size_t n_ghost() const { return size() - n_owned_; }

  /// Appends an owned particle (ghosts must have been cleared).
  void add(const std::array<double, 3>& pos, const std::array<double, 3>& vel, double mass, double density,
           std::uint64_t pid, Kind k, const std::array<double, 3>& normal = {0, 0, 0}, double wall_depth = 0.0,
           double wall_s_sf = 0.0);
  /// Removes owned particles whose flag is set (order of the rest kept). Clears ghosts.
  void remove_if(const std::vector<char>& remove);
  /// Reorders owned particles: new[i] = old[order[i]]. Clears ghosts.
  void permute(const std::vector<std::uint32_t>& order);
  void clear_ghosts();
  /// Appends a ghost copy of local particle `source` mapped by `image`.
  void add_ghost(std::uint32_t source, const ImageMap& image);
  /// Sets inv_rho and p_over_rho2 of the owned particles (and the ghosts too) from rho and p.
  void update_force_factors(bool ghosts_too = false);
  /// Owner -> local ghost copy, through each ghost's map, of every field with `flag`
  /// (kForwardKinematics or kForwardDensity). Remote ghosts are the Halo's (by message).
  void forward(unsigned flag);
  /// Doubles per particle that a refresh of the fields with `flag` carries.
  static std::size_t forwarded_size(unsigned flag);
  /// Writes particle i's fields with `flag`, mapped by `image`, to out[0, forwarded_size(flag)).
  void pack_forwarded(std::size_t i, const ImageMap& image, unsigned flag, double* out) const;
  /// Sets particle i's fields with `flag` from in[0, forwarded_size(flag)) (as pack wrote them).
  void unpack_forwarded(std::size_t i, unsigned flag, const double* in);

  /// Bytes held by the store (capacity, not size), for the memory report.
  std::size_t bytes() const;

private:
  void resize(std::size_t n);
  std::size_t n_owned_ = 0;
};

}  // namespace fracsph
