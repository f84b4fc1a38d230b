#include <catch2/catch.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "fracsph/core/engine.hpp"
#include "fracsph/core/errors.hpp"
#include "fracsph/io/checkpoint.hpp"
#include "test_support.hpp"

using namespace fracsph;
namespace fs = std::filesystem;

namespace {

std::string temp_dir(const char* name) {
  const auto d = fs::temp_directory_path() / (std::string("fracsph-test-") + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

}  // namespace

TEST_CASE("a restart continues bitwise as if the run had never stopped", "[checkpoint]") {
  const double dx = 5e-4;
  const int n = 6;
  const std::string out = temp_dir("restart");
  // Also with a contact-line friction strong enough to set the time step (on a block whose back
  // is a contact line): its limit comes from the last force pass, which a restart restores
  // instead of recomputing.
  const double zeta = GENERATE(0.0, 20.0);
  // And with particle shifting, which reads the last density pass's 1/rho before the step's own
  // (a restart must restore them: it did not).
  const double shifting = GENERATE(0.0, 0.5);
  Json c = zeta > 0.0 ? test::sliding_off_case(out, dx, n) : test::scene_case(out, dx, n);
  c["physics"]["contact_line_friction"] = zeta;
  c["physics"]["particle_shifting"] = shifting;
  Engine a(parse_case(c), test::scene_particles(dx, n));
  a.run_steps(60);
  if (zeta > 0.0) REQUIRE(a.dt_limit() == "contact-line");
  const std::int64_t rebuilds_before = a.list_rebuilds();
  const std::string path = a.write_checkpoint();
  REQUIRE(a.list_rebuilds() == rebuilds_before);  // writing one rebuilds nothing
  a.run_steps(60);

  Engine b(parse_case(c), read_checkpoint_file(path));
  REQUIRE(b.step_count() == 60);
  b.run_steps(60);
  REQUIRE(b.step_count() == a.step_count());
  REQUIRE(b.time() == a.time());
  REQUIRE(b.dt() == a.dt());
  REQUIRE(b.list_rebuilds() == a.list_rebuilds());
  auto differing_particles = [](const Engine& one, const Engine& other) {
    const auto& fa = one.fluid();
    const auto& fb = other.fluid();
    REQUIRE(fa.n_owned() == fb.n_owned());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < fa.n_owned(); ++i)
      differ += fa.id[i] != fb.id[i] || fa.x[i] != fb.x[i] || fa.y[i] != fb.y[i] || fa.z[i] != fb.z[i] ||
                fa.vx[i] != fb.vx[i] || fa.vy[i] != fb.vy[i] || fa.vz[i] != fb.vz[i] || fa.rho[i] != fb.rho[i] ||
                fa.p[i] != fb.p[i];
    return differ;
  };
  REQUIRE(differing_particles(a, b) == 0);
  REQUIRE(b.pair_force_pairs() == a.pair_force_pairs());
  // The watches continue too (a restart that started them afresh read another max_mach).
  REQUIRE(b.max_mach() == a.max_mach());
  REQUIRE(b.agitation() == a.agitation());

  // The run that wrote the checkpoint is the run that never wrote one (a checkpoint that rebuilt
  // the lists re-sorted the pair sums, and the two parted in the last bits).
  Engine never(parse_case(c), test::scene_particles(dx, n));
  never.run_steps(120);
  REQUIRE(never.time() == a.time());
  REQUIRE(never.list_rebuilds() == a.list_rebuilds());
  REQUIRE(differing_particles(a, never) == 0);
}

TEST_CASE("checkpoints are kept two at a time, and a damaged one is refused and the previous one used",
          "[checkpoint]") {
  const double dx = 5e-4;
  const int n = 5;
  const std::string out = temp_dir("keep");
  Json j = test::scene_case(out, dx, n);
  j["output"]["checkpoint_every_steps"] = 10;
  Engine e(parse_case(j), test::scene_particles(dx, n));
  e.run_steps(50);
  std::vector<std::string> files;
  for (const auto& f : fs::directory_iterator(out + "/checkpoints")) files.push_back(f.path().filename().string());
  std::sort(files.begin(), files.end());
  REQUIRE(files == std::vector<std::string>{"checkpoint_000000000040.h5", "checkpoint_000000000050.h5"});

  std::vector<std::string> notes;
  REQUIRE(find_latest_checkpoint(out, notes) == out + "/checkpoints/checkpoint_000000000050.h5");
  REQUIRE(notes.empty());

  // Truncate the newest: refused with its name and reason, and the search falls back.
  const std::string newest = out + "/checkpoints/checkpoint_000000000050.h5";
  fs::resize_file(newest, fs::file_size(newest) / 2);
  REQUIRE_THROWS_WITH(read_checkpoint_file(newest), Catch::Contains("checkpoint_000000000050.h5 refused"));
  REQUIRE(find_latest_checkpoint(out, notes) == out + "/checkpoints/checkpoint_000000000040.h5");
  REQUIRE(notes.size() == 1);
  REQUIRE(notes[0].find("checkpoint_000000000050.h5") != std::string::npos);

  // A file of another layout (here a frame: HDF5, but no checkpoint_format) is refused by name.
  std::string frame;
  for (const auto& f : fs::directory_iterator(out + "/frames"))
    if (f.path().extension() == ".h5") frame = f.path().string();
  REQUIRE(!frame.empty());
  REQUIRE_THROWS_WITH(read_checkpoint_file(frame), Catch::Contains("checkpoint_format none"));

  // Flip one byte in the middle of the older one's data: the checksum refuses it.
  const std::string older = out + "/checkpoints/checkpoint_000000000040.h5";
  {
    std::fstream f(older, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(0, std::ios::end);
    const auto size = static_cast<long long>(f.tellg());
    bool refused = false;
    // Find a byte whose change the checksum sees (metadata bytes may make the file unreadable:
    // that is a refusal too).
    for (long long off = size / 2; off < size && !refused; off += 97) {
      f.seekg(off);
      char c;
      f.read(&c, 1);
      f.seekp(off);
      const char flipped = static_cast<char>(c ^ 0x5a);
      f.write(&flipped, 1);
      f.flush();
      try {
        read_checkpoint_file(older);
      } catch (const CaseError& err) { refused = std::string(err.what()).find("refused") != std::string::npos; }
      if (!refused) {  // an unused byte: put it back and try another
        f.seekp(off);
        f.write(&c, 1);
        f.flush();
      }
    }
    REQUIRE(refused);
  }
  notes.clear();
  REQUIRE(find_latest_checkpoint(out, notes).empty());
  REQUIRE(notes.size() == 2);
}

TEST_CASE("checkpoints need an output folder", "[checkpoint][case]") {
  // The case alone is fine (a front end's -o may give the folder); an engine without one is not.
  Json j = test::basic_case(5e-4, 3e-3, true);
  j["output"]["checkpoint_every_steps"] = 10;
  const Case c = parse_case(j);
  REQUIRE_THROWS_WITH(Engine(c, test::scene_particles(5e-4, 6)), Catch::Contains("output.checkpoint_every_steps"));
}

TEST_CASE("a restart keeps the count of fluid that left through outflow faces", "[checkpoint][outflow]") {
  // The cohesive scene sliding off its plate through the x+ face, checkpointed part-way out.
  const double dx = 5e-4;
  const int n = 6;
  const std::string out = temp_dir("restart-outflow");
  const Json j = test::sliding_off_case(out, dx, n);
  Engine a(parse_case(j), test::scene_particles(dx, n, 0.0));
  a.run_steps(150);
  REQUIRE(a.outflow().total_particles() > 0);  // the checkpoint holds a partial count
  const std::string path = a.write_checkpoint();
  a.run_steps(60);

  Engine b(parse_case(j), read_checkpoint_file(path));
  REQUIRE(b.outflow().total_particles() > 0);  // restored, not restarted from zero
  b.run_steps(60);
  REQUIRE(b.outflow().particles == a.outflow().particles);
  REQUIRE(b.outflow().mass == a.outflow().mass);
  REQUIRE(b.fluid().x == a.fluid().x);
}

TEST_CASE("a checkpoint written before a case key existed restarts: the key reads as its default",
          "[checkpoint][case]") {
  // An older fracsph wrote its case without the domain's outflow keys; today's completed case
  // has them at their defaults, and the two are the same run.
  const double dx = 5e-4;
  const int n = 6;
  const std::string out = temp_dir("restart-older-case");
  const Json j = test::scene_case(out, dx, n);
  Engine a(parse_case(j), test::scene_particles(dx, n));
  a.run_steps(20);
  Checkpoint cp = read_checkpoint_file(a.write_checkpoint());
  Json older = Json::parse(cp.case_json);
  older["domain"].erase("outflow_lower");
  older["domain"].erase("outflow_upper");
  cp.case_json = older.dump();
  const std::string path = out + "/older.h5";
  write_checkpoint_file(path, cp);
  std::vector<std::string> notes;
  auto b = restart_engine(parse_case(j), path, notes);
  REQUIRE(b->step_count() == 20);
  Json other = j;  // a domain that does differ is still refused
  other["domain"]["outflow_upper"] = {false, false, true};
  REQUIRE_THROWS_AS(restart_engine(parse_case(other), path, notes), CaseError);
}

TEST_CASE("a checkpoint with fluid right at a mirror plane restarts (a run can put it there)",
          "[checkpoint][symmetry]") {
  // A particle and its own image repel in proportion to their distance, and a fold leaves a
  // particle that was d beyond the plane d inside it: nothing keeps a run's fluid 0.01 dx off the
  // plane, as the fresh-start check asks of composed particles.
  const double dx = 5e-4;
  const int n = 6;
  const std::string out = temp_dir("restart-mirror");
  Json j = test::scene_case(out, dx, n);
  j["domain"]["periodic"] = {false, true, false};
  j["domain"]["symmetry_lower"] = {true, false, false};
  j["domain"]["upper"][0] = 3.0 * n * dx;
  Engine a(parse_case(j), test::scene_particles(dx, n));
  a.run_steps(10);
  Checkpoint cp = read_checkpoint_file(a.write_checkpoint());
  std::size_t fluid = 0;
  while (cp.kind[fluid] != 0) ++fluid;
  // Where it is and where the lists were built: the restart rebuilds there.
  auto& position = const_cast<CheckpointField&>(cp.field("position")).values;
  position[3 * fluid] = cp.position_at_build[3 * fluid] = 1e-6 * dx;
  const std::string path = out + "/at-the-plane.h5";
  write_checkpoint_file(path, cp);
  std::vector<std::string> notes;
  auto b = restart_engine(parse_case(j), path, notes);
  b->run_steps(5);
  REQUIRE(b->step_count() == 15);
  // A fresh start from the same particles is refused, naming the plane.
  REQUIRE_THROWS_WITH(Engine(parse_case(j), cp.particles_at_build()), Catch::Contains("mirror plane"));
}
