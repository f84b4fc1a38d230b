#pragma once
// Restart checkpoints: the complete state of a run in float64, enough to continue it bitwise.
//
//   OUT/checkpoints/checkpoint_SSSSSSSSSSSS.h5   (S = step, zero padded, so names sort by step)
//     /particles/<field>   every field of the particle store's table marked kCheckpoint
//                          (particles/particle_store.hpp), by its name, rows x components:
//                          fluid rows first (n_fluid, each rank's particles in rank order), then walls
//     /particles/{id, kind}
//     /state/position_at_build   fluid rows: where each particle was at the last list rebuild
//     attributes: case (JSON), state (JSON: step, time, dt, dt_limit, contact_line_rate, next_id, list rebuilds,
//                 bounce-backs, output schedule, the frames written so far), checkpoint_format, version, checksum
//
// A checkpoint may be written at any step: it does not rebuild the lists (which would change the
// pair order, and so the trajectory, of the run that writes it). The restart rebuilds them with
// the fluid at position_at_build, which gives the lists, ghosts and order the writing run had,
// and then puts every particle where it is.
//
// Written atomically (tmp + rename); the newest `keep` are kept. On reading, the checksum (FNV-1a
// 64 over every array and the state text) is recomputed: a truncated or altered file is refused
// with its name and the reason, and `find_latest_checkpoint` falls back to the previous one,
// saying so.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fracsph/core/engine.hpp"
#include "fracsph/particles/particle_store.hpp"

namespace fracsph {

/// One field of the particle store's table, every row (fluid first), rows x components.
struct CheckpointField {
  std::string name;
  int components = 1;
  std::vector<double> values;
};

struct Checkpoint {
  std::size_t n_fluid = 0;
  std::vector<CheckpointField> fields;    // the kCheckpoint fields, in the table's order
  std::vector<std::uint64_t> id;          // every row
  std::vector<std::uint8_t> kind;         // every row
  std::vector<double> position_at_build;  // fluid rows, 3 each
  RestartState state;
  std::string case_json;

  std::size_t size() const { return id.size(); }
  /// The field called `name` (std::logic_error if the table has none: a programming error).
  const CheckpointField& field(const std::string& name) const;
  /// The rows as setup's input, the fluid at position_at_build.
  InitialParticles particles_at_build() const;
  /// Rows [first, first + st.n_owned()) from the kCheckpoint fields of st's owned particles.
  void put_rows(const ParticleStore& st, std::size_t first);
  /// Sets the kCheckpoint fields of st's owned particle i from row row_of[i].
  void restore_rows(ParticleStore& st, const std::vector<std::size_t>& row_of) const;
  /// For each owned particle of st, the row holding its id (rows [first, first + count)).
  std::vector<std::size_t> rows_of(const ParticleStore& st, std::size_t first, std::size_t count) const;
};

/// The layout version of the file; a checkpoint of another layout is refused by name.
constexpr std::int64_t kCheckpointFormat = 3;  // 3: the walls' own s_sf

/// Writes `cp` to `path` atomically.
void write_checkpoint_file(const std::string& path, const Checkpoint& cp);
/// Reads and verifies a checkpoint; CaseError naming the file and the reason if it is unusable.
Checkpoint read_checkpoint_file(const std::string& path);
/// Checkpoint files (checkpoint_*.h5) in `dir`, oldest first: the zero-padded step sorts them.
std::vector<std::string> list_checkpoints(const std::string& dir);
/// Removes all but the newest `keep` checkpoints in `dir`.
void prune_checkpoints(const std::string& dir, std::size_t keep);
/// The newest readable checkpoint in `directory`/checkpoints (or `directory` itself); for each
/// newer one that is refused, a line on `notes` says which and why. Empty if there is none.
std::string find_latest_checkpoint(const std::string& directory, std::vector<std::string>& notes);

/// An engine continuing `run_case` from `restart` ("latest": the newest usable checkpoint in
/// run_case.output.directory, or a checkpoint file). The checkpoint must have been written with
/// the same physics, domain and neighbours sections (CaseError otherwise); refused newer
/// checkpoints are described on `notes`. Every rank of `comm` reads the file; the run continues
/// on `comm` (on as many ranks as wrote it: bitwise; on another count: re-cut).
std::unique_ptr<Engine> restart_engine(const Case& run_case, const std::string& restart,
                                       std::vector<std::string>& notes,
                                       std::shared_ptr<Communicator> comm = std::make_shared<Communicator>());

}  // namespace fracsph
