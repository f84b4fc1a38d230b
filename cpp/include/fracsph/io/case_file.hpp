#pragma once
// A case on disk: CASE.json plus the initial particles in CASE.h5 (named by the JSON's
// "particles" key, relative to the JSON file). Read by fracsph-run, written by Python's
// Simulation.write_case through the same functions.
#include <string>
#include <utility>

#include "fracsph/core/case.hpp"
#include "fracsph/core/engine.hpp"

namespace fracsph {

/// Parses and validates CASE.json, then reads its particle file.
std::pair<Case, InitialParticles> load_case(const std::string& json_path);
/// Validates `document`, then writes json_path and the particle file beside it (both atomically).
void save_case(const std::string& json_path, Json document, const InitialParticles& particles);

}  // namespace fracsph
