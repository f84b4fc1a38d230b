#include "fracsph/io/frame_writer.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "fracsph/core/engine.hpp"
#include "fracsph/core/errors.hpp"
#include "fracsph/io/hdf5_file.hpp"
#include "fracsph/particles/particle_store.hpp"

#ifndef FRACSPH_VERSION
#define FRACSPH_VERSION "0.0.0"
#endif

namespace fracsph {
namespace fs = std::filesystem;

const char* version_string() { return FRACSPH_VERSION; }

namespace {

const char* kUnits = "SI: position m, velocity m/s, density kg/m^3, pressure Pa, mass kg, time s; kind 0 fluid, 1 wall";

// Writes the store's fields with any of `flags` under `group`: every owned particle, or only
// `rows` (a guard dump). One routine for frames, walls and dumps keeps the layout identical.
void write_store(h5::File& f, const ParticleStore& s, const std::string& group = "/particles",
                 const std::vector<std::size_t>* rows = nullptr, unsigned flags = ParticleStore::kOutput) {
  const std::size_t n = rows ? rows->size() : s.n_owned();
  auto row = [&](std::size_t k) { return rows ? (*rows)[k] : k; };
  std::vector<double> buf;
  for (const auto& field : ParticleStore::real_fields()) {
    if (!(field.flags & flags)) continue;
    buf.resize(n * field.components);
    for (int c = 0; c < field.components; ++c) {
      const auto& a = s.*field.comp[c];
      for (std::size_t k = 0; k < n; ++k) buf[k * field.components + c] = a[row(k)];
    }
    f.write(group + "/" + field.name, buf, n, field.components);
  }
  std::vector<std::uint64_t> id(n);
  std::vector<std::uint8_t> kind(n);
  for (std::size_t k = 0; k < n; ++k) {
    id[k] = s.id[row(k)];
    kind[k] = s.kind[row(k)];
  }
  f.write(group + "/id", id);
  f.write(group + "/kind", kind);
}

void common_attributes(h5::File& f, const std::string& case_json) {
  f.attribute("/", "version", std::string(version_string()));
  f.attribute("/", "units", std::string(kUnits));
  f.attribute("/", "case", case_json);
}

}  // namespace

FrameWriter::FrameWriter(const Case& c)
    : dir_(c.output.directory), case_json_(c.source.dump()), h_over_dx_(c.physics.h_over_dx) {
  std::error_code ec;
  fs::create_directories(fs::path(dir_) / "frames", ec);
  const std::string probe = (fs::path(dir_) / ".fracsph-write-test").string();
  std::ofstream f(probe);
  if (ec || !f) {
    throw CaseError("output.directory", "\"" + dir_ + "\"", "a writable folder",
                    "case key 'output.directory' = \"" + dir_ + "\": cannot create or write the folder" +
                        (ec ? " (" + ec.message() + ")" : std::string()));
  }
  f.close();
  std::remove(probe.c_str());
}

void FrameWriter::write_walls(const ParticleStore& walls) {
  n_walls_ = walls.n_owned();
  h5::write_atomically((fs::path(dir_) / "walls.h5").string(), [&](h5::File& f) {
    f.group("/particles");
    write_store(f, walls, "/particles", nullptr, ParticleStore::kOutput | ParticleStore::kWallOutput);
    common_attributes(f, case_json_);
    f.attribute("/", "h_over_dx", h_over_dx_);
  });
}

void FrameWriter::write_frame(const ParticleStore& fluid, double time, std::int64_t step, double dt,
                              const Attributes& extra) {
  char name[64];
  std::snprintf(name, sizeof name, "frame_%06zu.h5", frames_.size());
  const std::string rel = std::string("frames/") + name;
  h5::write_atomically((fs::path(dir_) / rel).string(), [&](h5::File& f) {
    f.group("/particles");
    write_store(f, fluid);
    common_attributes(f, case_json_);
    f.attribute("/", "time", time);
    f.attribute("/", "step", step);
    f.attribute("/", "dt", dt);
    f.attribute("/", "h_over_dx", h_over_dx_);
    for (const auto& [key, value] : extra) f.attribute("/", key, value);
  });
  frames_.push_back({rel, time, fluid.n_owned(), step});
  write_index();
}

void FrameWriter::finish(const ParticleStore& fluid, double time, std::int64_t step, double dt,
                         const Attributes& extra) {
  if (frames_.empty() || frames_.back().step != step) write_frame(fluid, time, step, dt, extra);
}

std::string FrameWriter::frames_json() const {
  Json a = Json::array();
  for (const auto& f : frames_) a.push_back({{"file", f.file}, {"time", f.time}, {"n", f.n}, {"step", f.step}});
  return a.dump();
}

void FrameWriter::restore_frames(const std::string& json) {
  frames_.clear();
  for (const auto& f : Json::parse(json))
    frames_.push_back({f["file"].get<std::string>(), f["time"].get<double>(), f["n"].get<std::size_t>(),
                       f["step"].get<std::int64_t>()});
}

void FrameWriter::write_index() {
  // XDMF 3: a static walls grid and a temporal collection of point clouds (Polyvertex).
  std::ostringstream x;
  x.precision(17);
  auto grid = [&](const std::string& name, const std::string& file, std::size_t n, const double* time,
                  bool walls = false) {
    x << "      <Grid Name=\"" << name << "\" GridType=\"Uniform\">\n";
    if (time) x << "        <Time Value=\"" << *time << "\"/>\n";
    x << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\"/>\n"
      << "        <Geometry GeometryType=\"XYZ\"><DataItem Dimensions=\"" << n
      << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << file
      << ":/particles/position</DataItem></Geometry>\n";
    const char* vec[] = {"velocity"};
    for (const char* v : vec)
      x << "        <Attribute Name=\"" << v << "\" AttributeType=\"Vector\" Center=\"Node\"><DataItem Dimensions=\""
        << n << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << file << ":/particles/" << v
        << "</DataItem></Attribute>\n";
    std::vector<const char*> sca = {"density", "pressure", "mass"};
    if (walls) sca.push_back("s_sf");  // each wall's own adhesion: a coated wall shows apart
    for (const char* s : sca)
      x << "        <Attribute Name=\"" << s << "\" AttributeType=\"Scalar\" Center=\"Node\"><DataItem Dimensions=\""
        << n << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << file << ":/particles/" << s
        << "</DataItem></Attribute>\n";
    x << "        <Attribute Name=\"id\" AttributeType=\"Scalar\" Center=\"Node\"><DataItem Dimensions=\"" << n
      << "\" NumberType=\"UInt\" Precision=\"8\" Format=\"HDF\">" << file << ":/particles/id</DataItem></Attribute>\n";
    x << "      </Grid>\n";
  };
  x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n  <Domain>\n";
  if (n_walls_ > 0) {
    x << "    <Grid Name=\"walls\" GridType=\"Collection\" CollectionType=\"Spatial\">\n";
    grid("walls", "walls.h5", n_walls_, nullptr, true);
    x << "    </Grid>\n";
  }
  x << "    <Grid Name=\"fluid\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const auto& fr : frames_) grid("fluid", fr.file, fr.n, &fr.time);
  x << "    </Grid>\n  </Domain>\n</Xdmf>\n";
  h5::write_text_atomically((fs::path(dir_) / "fracsph.xdmf").string(), x.str());
}

void write_particles(const std::string& path, const InitialParticles& p, const std::string& case_json) {
  h5::write_atomically(path, [&](h5::File& f) {
    f.group("/particles");
    const std::size_t n = p.size();
    f.write("/particles/position", p.position, n, 3);
    f.write("/particles/velocity", p.velocity, n, 3);
    f.write("/particles/mass", p.mass, n, 1);
    f.write("/particles/density", p.density, n, 1);
    f.write("/particles/id", p.id);
    f.write("/particles/kind", p.kind);
    if (!p.normal.empty()) {
      f.write("/particles/normal", p.normal, n, 3);
      f.write("/particles/depth", p.depth, n, 1);
    }
    if (!p.s_sf.empty()) f.write("/particles/s_sf", p.s_sf, n, 1);
    common_attributes(f, case_json);
  });
}

void write_guard_dump(const std::string& path, const ParticleStore& fluid, const std::vector<std::size_t>& fluid_rows,
                      const ParticleStore& walls, const std::vector<std::size_t>& wall_rows, const GuardReport& report,
                      const std::string& case_json) {
  h5::write_atomically(path, [&](h5::File& f) {
    // Every real field (acceleration and the half-step velocity too): the state the guard saw.
    f.group("/particles");
    write_store(f, fluid, "/particles", &fluid_rows, ParticleStore::kAllFields);
    f.group("/walls");
    write_store(f, walls, "/walls", &wall_rows, ParticleStore::kAllFields);
    common_attributes(f, case_json);
    f.attribute("/", "guard_kind", report.kind);
    f.attribute("/", "guard_line", report.line());
    f.attribute("/", "step", report.step);
    f.attribute("/", "time", report.time);
    f.attribute("/", "particle_id", static_cast<std::int64_t>(report.particle_id));
    f.attribute("/", "field", report.field);
    f.attribute("/", "value", report.value);
  });
}

InitialParticles read_particles(const std::string& path) {
  h5::File f = h5::File::open_read(path);
  InitialParticles p;
  std::size_t rows = 0, cols = 0;
  // A dataset that cannot be read (missing, of another type, declaring more rows than can be
  // held) is refused under its own key.
  auto read = [&](const char* name, auto&& get) {
    try {
      return get(std::string("/particles/") + name);
    } catch (const std::exception& e) {  // HDF5's errors, and no memory for what it declares
      throw CaseError(std::string("particles.") + name, path, "a readable dataset /particles/" + std::string(name),
                      e.what());
    }
  };
  auto read_double = [&](const char* name, std::size_t want_cols) {
    auto v = read(name, [&](const std::string& n) { return f.read_double(n, rows, cols); });
    if (cols != want_cols)
      throw CaseError(std::string("particles.") + name, std::to_string(cols), std::to_string(want_cols),
                      path + ": /particles/" + name + " has " + std::to_string(cols) + " columns, expected " +
                          std::to_string(want_cols));
    return v;
  };
  p.position = read_double("position", 3);
  p.velocity = read_double("velocity", 3);
  p.mass = read_double("mass", 1);
  p.density = read_double("density", 1);
  p.id = read("id", [&](const std::string& n) { return f.read_u64(n); });
  p.kind = read("kind", [&](const std::string& n) { return f.read_u8(n); });
  if (f.has("/particles/normal")) {
    p.normal = read_double("normal", 3);
    p.depth = read_double("depth", 1);
  }
  if (f.has("/particles/s_sf")) p.s_sf = read_double("s_sf", 1);
  return p;
}

}  // namespace fracsph
