#pragma once
// The one output writer: HDF5 frames plus an XDMF index for ParaView.
//
//   OUT/walls.h5                 walls, written once
//   OUT/frames/frame_NNNNNN.h5   one file per output time: /particles/{position, velocity,
//                                density, pressure, mass, id, kind}; attributes time, step, dt,
//                                units, version, h_over_dx and the case (JSON); with
//                                outflow faces also outflow_particles, outflow_mass_kg and
//                                outflow_mass_kg_<face> (x-, x+, ...: each outflow face), the
//                                fluid that has left so far
//   OUT/fracsph.xdmf             index of walls + the time series, rewritten atomically after
//                                every frame so ParaView can open a run that is still going
// Also used for the initial-particle file of a case (write_particles) and read back by
// read_particles: one layout for every particle file fracsph writes.
#include <string>
#include <utility>
#include <vector>

#include "fracsph/core/case.hpp"

namespace fracsph {

class ParticleStore;
struct InitialParticles;
struct GuardReport;

class FrameWriter {
public:
  /// Creates the output folder (CaseError if it cannot be written).
  explicit FrameWriter(const Case& c);
  void write_walls(const ParticleStore& walls);
  /// Scalar attributes of a frame beyond time, step and dt (name, value).
  using Attributes = std::vector<std::pair<std::string, double>>;
  void write_frame(const ParticleStore& fluid, double time, std::int64_t step, double dt, const Attributes& extra = {});
  /// Writes a last frame unless the latest one is at this step.
  void finish(const ParticleStore& fluid, double time, std::int64_t step, double dt, const Attributes& extra = {});
  const std::string& directory() const { return dir_; }
  /// The frames written so far as JSON (checkpointed), and their restoration on restart.
  std::string frames_json() const;
  void restore_frames(const std::string& json);

private:
  void write_index();
  std::string dir_;
  std::string case_json_;
  double h_over_dx_;
  std::size_t n_walls_ = 0;
  struct FrameInfo {
    std::string file;
    double time;
    std::size_t n;
    std::int64_t step;
  };
  std::vector<FrameInfo> frames_;
};

/// Writes initial particles in the frame layout (used by Python's write_case).
void write_particles(const std::string& path, const InitialParticles& p, const std::string& case_json);
/// Reads a particle file written by write_particles or a frame (fluid and walls).
InitialParticles read_particles(const std::string& path);

/// A guard's dump file: the offending particle and its neighbours (fluid under /particles, walls
/// under /walls, every field) with the guard's report as attributes. Written atomically.
void write_guard_dump(const std::string& path, const ParticleStore& fluid, const std::vector<std::size_t>& fluid_rows,
                      const ParticleStore& walls, const std::vector<std::size_t>& wall_rows, const GuardReport& report,
                      const std::string& case_json);

const char* version_string();

}  // namespace fracsph
