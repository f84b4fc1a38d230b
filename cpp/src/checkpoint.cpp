#include "fracsph/io/checkpoint.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "fracsph/core/errors.hpp"
#include "fracsph/io/frame_writer.hpp"
#include "fracsph/io/hdf5_file.hpp"

namespace fracsph {
namespace fs = std::filesystem;

namespace {

// FNV-1a, 64 bit, over raw bytes: cheap, and any changed, missing or truncated array changes it.
struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= c[i];
      h *= 1099511628211ull;
    }
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    const std::uint64_t n = v.size();
    bytes(&n, sizeof n);
    if (!v.empty()) bytes(v.data(), v.size() * sizeof(T));
  }
  void text(const std::string& s) { vec(std::vector<char>(s.begin(), s.end())); }
};

std::string state_json(const RestartState& s) {
  Json j = {{"step", s.step},
            {"rebuilds", s.rebuilds},
            {"bounce_backs", s.bounce_backs},
            {"next_output_step", s.next_output_step},
            {"time", s.time},
            {"dt", s.dt},
            {"next_output_time", s.next_output_time},
            {"dt_limit", s.dt_limit},
            {"next_id", s.next_id},
            {"contact_line_rate", s.contact_line_rate},
            {"frames", Json::parse(s.frames_json)},
            {"ranks", s.ranks},
            {"rank_counts", s.rank_counts},
            {"partition", s.partition},
            {"outflow_particles", s.outflow_particles},
            {"outflow_mass", s.outflow_mass},
            {"inlet_state", s.inlet_state},
            {"ledger", s.ledger},
            {"watches", s.watches}};
  return j.dump();
}

RestartState parse_state(const std::string& text) {
  const Json j = Json::parse(text);
  RestartState s;
  s.step = j.at("step").get<std::int64_t>();
  s.rebuilds = j.at("rebuilds").get<std::int64_t>();
  s.bounce_backs = j.at("bounce_backs").get<std::int64_t>();
  s.next_output_step = j.at("next_output_step").get<std::int64_t>();
  s.time = j.at("time").get<double>();
  s.dt = j.at("dt").get<double>();
  s.next_output_time = j.at("next_output_time").get<double>();
  s.dt_limit = j.at("dt_limit").get<std::string>();
  // Absent in checkpoints written before the contact-line friction existed (and so without it).
  s.contact_line_rate = j.value("contact_line_rate", 0.0);
  s.next_id = j.at("next_id").get<std::uint64_t>();
  s.frames_json = j.at("frames").dump();
  // The decomposition the fluid rows were written in (rank order); absent: one rank.
  s.ranks = j.value("ranks", std::int64_t{1});
  if (j.contains("rank_counts")) s.rank_counts = j.at("rank_counts").get<std::vector<std::int64_t>>();
  if (j.contains("partition")) s.partition = j.at("partition").get<std::vector<double>>();
  // What left through outflow faces; absent in checkpoints written before outflow faces existed.
  if (j.contains("outflow_particles")) s.outflow_particles = j.at("outflow_particles").get<std::vector<std::int64_t>>();
  if (j.contains("outflow_mass")) s.outflow_mass = j.at("outflow_mass").get<std::vector<double>>();
  // The inlets' state; absent in checkpoints written before inlets existed (and so without any).
  if (j.contains("inlet_state")) s.inlet_state = j.at("inlet_state").get<std::vector<double>>();
  if (j.contains("ledger")) s.ledger = j.at("ledger").get<std::vector<double>>();
  if (j.contains("watches")) s.watches = j.at("watches").get<std::vector<double>>();
  return s;
}

std::string checksum(const Checkpoint& cp, const std::string& state) {
  Fnv f;
  for (const auto& field : cp.fields) f.text(field.name), f.vec(field.values);
  f.vec(cp.id), f.vec(cp.kind), f.vec(cp.position_at_build);
  f.text(state), f.text(cp.case_json);
  char b[32];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(f.h));
  return b;
}

}  // namespace

const CheckpointField& Checkpoint::field(const std::string& name) const {
  for (const auto& f : fields)
    if (f.name == name) return f;
  throw std::logic_error("Checkpoint::field: no field '" + name + "'");
}

InitialParticles Checkpoint::particles_at_build() const {
  InitialParticles p;
  p.position = field("position").values;
  std::copy(position_at_build.begin(), position_at_build.end(), p.position.begin());
  p.velocity = field("velocity").values;
  p.mass = field("mass").values;
  p.density = field("density").values;
  p.normal = field("normal").values;
  p.depth = field("depth").values;
  p.s_sf = field("s_sf").values;
  p.id = id;
  p.kind = kind;
  return p;
}

void Checkpoint::put_rows(const ParticleStore& st, std::size_t first) {
  const std::size_t n = st.n_owned();
  if (fields.empty())
    for (const auto& f : ParticleStore::real_fields())
      if (f.flags & ParticleStore::kCheckpoint) fields.push_back({f.name, f.components, {}});
  std::size_t k = 0;
  for (const auto& f : ParticleStore::real_fields()) {
    if (!(f.flags & ParticleStore::kCheckpoint)) continue;
    auto& out = fields[k++].values;
    out.resize(std::max(out.size(), (first + n) * f.components));
    for (int c = 0; c < f.components; ++c) {
      const auto& a = st.*f.comp[c];
      for (std::size_t i = 0; i < n; ++i) out[(first + i) * f.components + c] = a[i];
    }
  }
  id.resize(std::max(id.size(), first + n));
  kind.resize(std::max(kind.size(), first + n));
  std::copy(st.id.begin(), st.id.begin() + static_cast<std::ptrdiff_t>(n),
            id.begin() + static_cast<std::ptrdiff_t>(first));
  std::copy(st.kind.begin(), st.kind.begin() + static_cast<std::ptrdiff_t>(n),
            kind.begin() + static_cast<std::ptrdiff_t>(first));
}

void Checkpoint::restore_rows(ParticleStore& st, const std::vector<std::size_t>& row_of) const {
  for (const auto& f : ParticleStore::real_fields()) {
    if (!(f.flags & ParticleStore::kCheckpoint)) continue;
    const auto& in = field(f.name).values;
    for (int c = 0; c < f.components; ++c) {
      auto& a = st.*f.comp[c];
      for (std::size_t i = 0; i < st.n_owned(); ++i) a[i] = in[row_of[i] * f.components + c];
    }
  }
}

std::vector<std::size_t> Checkpoint::rows_of(const ParticleStore& st, std::size_t first, std::size_t count) const {
  // By id, not by position in the store: robust even if a rebuild's cell sort were not the
  // identity on sorted input.
  std::vector<std::pair<std::uint64_t, std::size_t>> by_id(count);
  for (std::size_t k = 0; k < count; ++k) by_id[k] = {id[first + k], first + k};
  std::sort(by_id.begin(), by_id.end());
  std::vector<std::size_t> rows(st.n_owned());
  for (std::size_t i = 0; i < st.n_owned(); ++i) {
    const auto it = std::lower_bound(by_id.begin(), by_id.end(), std::make_pair(st.id[i], std::size_t(0)));
    if (it == by_id.end() || it->first != st.id[i])
      throw std::logic_error("Checkpoint::rows_of: particle id " + std::to_string(st.id[i]) + " not in the checkpoint");
    rows[i] = it->second;
  }
  return rows;
}

void write_checkpoint_file(const std::string& path, const Checkpoint& cp) {
  const std::string state = state_json(cp.state);
  const std::size_t n = cp.size(), nf = cp.n_fluid;
  h5::write_atomically(path, [&](h5::File& f) {
    f.group("/particles");
    for (const auto& field : cp.fields)
      f.write("/particles/" + field.name, field.values, n, static_cast<std::size_t>(field.components));
    f.write("/particles/id", cp.id);
    f.write("/particles/kind", cp.kind);
    f.group("/state");
    f.write("/state/position_at_build", cp.position_at_build, nf, 3);
    f.attribute("/", "n_fluid", static_cast<std::int64_t>(nf));
    f.attribute("/", "checkpoint_format", std::to_string(kCheckpointFormat));
    f.attribute("/", "state", state);
    f.attribute("/", "case", cp.case_json);
    f.attribute("/", "version", std::string(version_string()));
    f.attribute("/", "units", std::string("SI; a fracsph restart checkpoint (fracsph-run --restart)"));
    f.attribute("/", "checksum", checksum(cp, state));
  });
}

Checkpoint read_checkpoint_file(const std::string& path) {
  auto refuse = [&](const std::string& why) -> CaseError {
    return CaseError("restart", path, "a complete fracsph checkpoint", "checkpoint " + path + " refused: " + why);
  };
  if (!fs::exists(path)) throw refuse("no such file");
  Checkpoint cp;
  std::string state, stored;
  try {
    h5::File f = h5::File::open_read(path);
    std::string format;
    try {
      format = f.read_string_attribute("/", "checkpoint_format");
    } catch (const std::exception&) { format = "none"; }
    if (format != std::to_string(kCheckpointFormat))
      throw refuse("checkpoint_format " + format + ", this fracsph reads format " + std::to_string(kCheckpointFormat) +
                   (format == "none" ? " (an older layout, or not a checkpoint)" : "") +
                   ": it cannot be continued; run the case from its start");
    std::size_t rows = 0, cols = 0;
    for (const auto& field : ParticleStore::real_fields()) {
      if (!(field.flags & ParticleStore::kCheckpoint)) continue;
      const std::string name = std::string("/particles/") + field.name;
      if (!f.has(name)) throw refuse(name + " is missing (another checkpoint format)");
      cp.fields.push_back({field.name, field.components, f.read_double(name, rows, cols)});
      if (cols != static_cast<std::size_t>(field.components))
        throw refuse(name + " has " + std::to_string(cols) + " columns, expected " + std::to_string(field.components));
    }
    cp.id = f.read_u64("/particles/id");
    cp.kind = f.read_u8("/particles/kind");
    cp.position_at_build = f.read_double("/state/position_at_build", rows, cols);
    if (cols != 3) throw refuse("/state/position_at_build has " + std::to_string(cols) + " columns, expected 3");
    cp.n_fluid = rows;
    state = f.read_string_attribute("/", "state");
    cp.case_json = f.read_string_attribute("/", "case");
    stored = f.read_string_attribute("/", "checksum");
  } catch (const CaseError&) { throw; } catch (const std::exception& e) {
    throw refuse(std::string("unreadable (") + e.what() + "); truncated or not a checkpoint");
  }
  const std::string got = checksum(cp, state);
  if (got != stored) throw refuse("checksum " + got + " does not match the stored " + stored + " (altered or damaged)");
  try {
    cp.state = parse_state(state);
  } catch (const std::exception& e) { throw refuse(std::string("bad state record (") + e.what() + ")"); }
  if (cp.n_fluid > cp.size()) throw refuse("more fluid rows than particles");
  if (cp.kind.size() != cp.size()) throw refuse("/particles/kind has another row count than /particles/id");
  for (std::size_t k = 0; k < cp.size(); ++k)
    if ((cp.kind[k] == static_cast<std::uint8_t>(Kind::fluid)) != (k < cp.n_fluid))
      throw refuse("row " + std::to_string(k) + " is " + (k < cp.n_fluid ? "not fluid" : "fluid") +
                   ": the first n_fluid rows must be the fluid, the rest walls");
  std::int64_t counted = 0;
  for (const std::int64_t c : cp.state.rank_counts) counted += c;
  if (!cp.state.rank_counts.empty() && counted != static_cast<std::int64_t>(cp.n_fluid))
    throw refuse("the ranks' fluid counts add to " + std::to_string(counted) + ", not the " +
                 std::to_string(cp.n_fluid) + " fluid rows");
  for (const auto& field : cp.fields)
    if (field.values.size() != cp.size() * static_cast<std::size_t>(field.components))
      throw refuse("/particles/" + field.name + " has another row count than /particles/id");
  return cp;
}

std::vector<std::string> list_checkpoints(const std::string& dir) {
  std::vector<std::string> all;
  if (!fs::is_directory(dir)) return all;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("checkpoint_", 0) == 0 && f.size() > 3 && f.substr(f.size() - 3) == ".h5")
      all.push_back(e.path().string());
  }
  std::sort(all.begin(), all.end());
  return all;
}

void prune_checkpoints(const std::string& dir, std::size_t keep) {
  const auto all = list_checkpoints(dir);
  for (std::size_t k = 0; k + keep < all.size(); ++k) fs::remove(all[k]);
}

std::string find_latest_checkpoint(const std::string& directory, std::vector<std::string>& notes) {
  fs::path dir = fs::path(directory) / "checkpoints";
  if (!fs::is_directory(dir)) dir = fs::path(directory);
  auto all = list_checkpoints(dir.string());
  for (auto it = all.rbegin(); it != all.rend(); ++it) {  // newest (highest step) first
    try {
      read_checkpoint_file(*it);
      return *it;
    } catch (const CaseError& e) { notes.push_back(std::string(e.what()) + "; trying the previous checkpoint"); }
  }
  return "";
}

std::unique_ptr<Engine> restart_engine(const Case& run_case, const std::string& restart,
                                       std::vector<std::string>& notes, std::shared_ptr<Communicator> comm) {
  std::string path = restart;
  if (restart == "latest") {
    path = find_latest_checkpoint(run_case.output.directory, notes);
    if (path.empty())
      throw CaseError("restart", "latest", "a usable checkpoint",
                      "--restart latest: no usable checkpoint in " + run_case.output.directory + "/checkpoints");
  }
  const Checkpoint cp = read_checkpoint_file(path);
  // The saved case completed with today's defaults: a key added since the checkpoint was written
  // (domain.outflow_lower, say) reads as its default there, as it did in that run.
  const Json saved = parse_case(Json::parse(cp.case_json)).source;
  for (const char* section : {"physics", "domain", "neighbors", "inlets"})
    if (saved.at(section) != run_case.source.at(section))
      throw CaseError(std::string("restart.") + section, path,
                      std::string("the same ") + section + " as the checkpoint",
                      "checkpoint " + path + " was written with another '" + section +
                          "' section than this case: a restart continues the same run");
  notes.push_back("restarting from " + path);
  return std::make_unique<Engine>(run_case, cp, std::move(comm));
}

}  // namespace fracsph
