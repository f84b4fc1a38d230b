#pragma once
// Restart checkpoints: the complete state of a run in float64, enough to continue it bitwise.
//
//   OUT/checkpoints/checkpoint_SSSSSSSSSSSS.h5   (S = step, zero padded, so names sort by step)
//     /particles/{position, velocity, mass, density, id, kind, normal, depth}   fluid, then walls
//     /state/{velocity_extrapolated, acceleration, pressure}                     fluid rows
//     attributes: case (JSON), state (JSON: step, time, dt, dt_limit, contact_line_rate, next_id, list rebuilds,
//                 bounce-backs, output schedule, the frames written so far), version, checksum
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

namespace fracsph {

struct Checkpoint {
  InitialParticles particles;          // fluid rows first (n_fluid), then walls
  std::size_t n_fluid = 0;
  std::vector<double> velocity_extrapolated, acceleration, pressure;   // fluid rows
  RestartState state;
  std::string case_json;
};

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
std::unique_ptr<Engine> restart_engine(const Case& run_case, const std::string& restart, std::vector<std::string>& notes,
                                       std::shared_ptr<Communicator> comm = std::make_shared<Communicator>());

}  // namespace fracsph
