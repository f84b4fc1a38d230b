#include "fracsph/io/case_file.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "fracsph/core/errors.hpp"
#include "fracsph/io/frame_writer.hpp"
#include "fracsph/io/hdf5_file.hpp"

namespace fracsph {
namespace fs = std::filesystem;

std::pair<Case, InitialParticles> load_case(const std::string& json_path) {
  std::ifstream in(json_path);
  if (!in)
    throw CaseError("case", "\"" + json_path + "\"", "a readable JSON file", "cannot read case file " + json_path);
  Json doc;
  try {
    doc = Json::parse(in);
  } catch (const Json::exception& e) {  // a syntax error, or a number beyond a double (1e999)
    throw CaseError("case", "\"" + json_path + "\"", "valid JSON", json_path + ": not valid JSON: " + e.what());
  }
  if (!doc.is_object())
    throw CaseError("case", "\"" + json_path + "\"", "a JSON object",
                    json_path + ": a case must be a JSON object, not " + doc.type_name());
  Case c = parse_case(doc);
  if (c.particles_file.empty())
    throw CaseError("particles", "", "an HDF5 file name",
                    json_path + ": the case names no particle file ('particles')");
  fs::path p = fs::path(c.particles_file);
  if (p.is_relative()) p = fs::path(json_path).parent_path() / p;
  InitialParticles init;
  try {
    init = read_particles(p.string());
  } catch (const CaseError&) { throw; } catch (const std::exception& e) {
    throw CaseError("particles", "\"" + p.string() + "\"", "a fracsph particle file", e.what());
  }
  return {std::move(c), std::move(init)};
}

void save_case(const std::string& json_path, Json document, const InitialParticles& particles) {
  fs::path jp(json_path);
  fs::path h5 = jp;
  h5.replace_extension(".h5");
  document["particles"] = h5.filename().string();
  Case c = parse_case(document);  // validate before writing anything
  if (!jp.parent_path().empty()) fs::create_directories(jp.parent_path());
  write_particles(h5.string(), particles, c.source.dump());
  h5::write_text_atomically(json_path, c.source.dump(2) + "\n");
}

}  // namespace fracsph
