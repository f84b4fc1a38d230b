// _fracsph: the pybind11 face of the C++ core. Thin by design: Python composes cases and
// analyses results; the time loop, the case schema and the file formats live in C++.
#include <algorithm>
#include <chrono>
#include <functional>
#include <limits>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <omp.h>

#include "fracsph/app/run_case.hpp"
#include "fracsph/core/case.hpp"
#include "fracsph/core/engine.hpp"
#include "fracsph/core/errors.hpp"
#include "fracsph/io/case_file.hpp"
#include "fracsph/io/checkpoint.hpp"
#include "fracsph/io/frame_writer.hpp"

namespace py = pybind11;

namespace {

/// Runs `run` (a step loop of `e`) without the GIL, and stops it at a step's end on Ctrl-C.
/// Without the GIL Python's SIGINT handler only sets a flag, which Python would look at once
/// the loop returned: hours later for a large drop. So at most every 0.2 s of wall time the
/// stop request takes the GIL and runs PyErr_CheckSignals; a KeyboardInterrupt stops the loop
/// (on every rank: Engine::stop_requested) and is raised here. The engine is left at a whole
/// step, so the run can go on. The request the engine had (SIGTERM, wall time) still applies.
template <class Run>
void run_interruptible(fracsph::Engine& e, Run&& run) {
  const fracsph::Engine::StopRequest previous = e.stop_request();
  bool interrupted = false;
  auto last_check = std::chrono::steady_clock::now();
  e.set_stop_request([&]() -> std::string {
    if (previous)
      if (std::string why = previous(); !why.empty()) return why;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_check < std::chrono::milliseconds(200)) return "";
    last_check = now;
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() == 0) return "";
    interrupted = true;  // the KeyboardInterrupt stays set, for error_already_set below
    return "KeyboardInterrupt";
  });
  try {
    py::gil_scoped_release release;
    run();
  } catch (...) {
    e.set_stop_request(previous);
    throw;
  }
  e.set_stop_request(previous);
  if (interrupted) throw py::error_already_set();
}

}  // namespace
using namespace fracsph;

namespace {

/// The engine's communicator for an mpi4py communicator (through its Fortran handle, so the
/// module needs no mpi4py headers), or the single-rank one for None.
std::shared_ptr<Communicator> communicator_of(const py::object& comm) {
  if (comm.is_none()) return std::make_shared<Communicator>();
  if (!py::hasattr(comm, "py2f"))
    throw CaseError("comm", py::str(py::type::of(comm)).cast<std::string>(), "an mpi4py communicator or None",
                    "comm must be an mpi4py communicator (e.g. mpi4py.MPI.COMM_WORLD) or None");
  return communicator_from_fortran(comm.attr("py2f")().cast<long>());
}

template <class T>
py::array_t<T> copy_rows(const std::vector<T>* comps[], int ncomp, std::size_t n) {
  std::vector<py::ssize_t> shape = ncomp == 1 ? std::vector<py::ssize_t>{static_cast<py::ssize_t>(n)}
                                              : std::vector<py::ssize_t>{static_cast<py::ssize_t>(n), ncomp};
  py::array_t<T> out(shape);
  T* d = out.mutable_data();
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < ncomp; ++c) d[i * ncomp + c] = (*comps[c])[i];
  return out;
}

py::object field_of(const ParticleStore& s, const std::string& name) {
  const std::size_t n = s.n_owned();
  if (name == "id") {
    const std::vector<std::uint64_t>* c[1] = {&s.id};
    return copy_rows<std::uint64_t>(c, 1, n);
  }
  if (name == "kind") {
    const std::vector<std::uint8_t>* c[1] = {&s.kind};
    return copy_rows<std::uint8_t>(c, 1, n);
  }
  std::vector<std::string> names;
  for (const auto& f : ParticleStore::real_fields()) {
    names.emplace_back(f.name);
    if (name != f.name) continue;
    const std::vector<double>* c[3] = {nullptr, nullptr, nullptr};
    for (int k = 0; k < f.components; ++k) c[k] = &(s.*f.comp[k]);
    return copy_rows<double>(c, f.components, n);
  }
  names.emplace_back("id");
  names.emplace_back("kind");
  std::string hint = did_you_mean(name, names);
  throw py::key_error("unknown particle field '" + name + "'" + (hint.empty() ? "" : "; did you mean '" + hint + "'?"));
}

InitialParticles to_initial(py::array_t<double, py::array::c_style | py::array::forcecast> position,
                            py::array_t<double, py::array::c_style | py::array::forcecast> velocity,
                            py::array_t<double, py::array::c_style | py::array::forcecast> mass,
                            py::array_t<double, py::array::c_style | py::array::forcecast> density,
                            py::array_t<std::uint64_t, py::array::c_style | py::array::forcecast> id,
                            py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> kind,
                            py::object normal, py::object depth, py::object s_sf) {
  InitialParticles p;
  if (!s_sf.is_none()) {
    auto s = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(s_sf);
    if (!s) throw std::invalid_argument("s_sf must be a float array");
    p.s_sf.assign(s.data(), s.data() + s.size());
  }
  if (!normal.is_none()) {
    auto n = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(normal);
    auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(depth);
    if (!n || !d) throw std::invalid_argument("normal and depth must be float arrays");
    p.normal.assign(n.data(), n.data() + n.size());
    p.depth.assign(d.data(), d.data() + d.size());
  }
  p.position.assign(position.data(), position.data() + position.size());
  p.velocity.assign(velocity.data(), velocity.data() + velocity.size());
  p.mass.assign(mass.data(), mass.data() + mass.size());
  p.density.assign(density.data(), density.data() + density.size());
  p.id.assign(id.data(), id.data() + id.size());
  p.kind.assign(kind.data(), kind.data() + kind.size());
  return p;
}

py::dict initial_to_dict(const InitialParticles& p) {
  const std::size_t n = p.size();
  py::dict d;
  auto arr2 = [n](const std::vector<double>& v) {
    py::array_t<double> a({static_cast<py::ssize_t>(n), py::ssize_t(3)});
    std::copy(v.begin(), v.end(), a.mutable_data());
    return a;
  };
  d["position"] = arr2(p.position);
  d["velocity"] = arr2(p.velocity);
  d["mass"] = py::array_t<double>(static_cast<py::ssize_t>(n), p.mass.data());
  d["density"] = py::array_t<double>(static_cast<py::ssize_t>(n), p.density.data());
  d["id"] = py::array_t<std::uint64_t>(static_cast<py::ssize_t>(n), p.id.data());
  d["kind"] = py::array_t<std::uint8_t>(static_cast<py::ssize_t>(n), p.kind.data());
  if (!p.normal.empty()) {
    d["normal"] = arr2(p.normal);
    d["depth"] = py::array_t<double>(static_cast<py::ssize_t>(n), p.depth.data());
  }
  if (!p.s_sf.empty()) d["s_sf"] = py::array_t<double>(static_cast<py::ssize_t>(n), p.s_sf.data());
  return d;
}

}  // namespace

PYBIND11_MODULE(_fracsph, m) {
  m.doc() = "fracsph C++ core";
  m.attr("__version__") = version_string();

  // C++ errors become the classes of fracsph.errors, with their structured fields.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const CaseError& e) {
      py::object cls = py::module_::import("fracsph.errors").attr("CaseError");
      py::object err =
          cls(e.what(), py::arg("key") = e.key(), py::arg("value") = e.value(), py::arg("allowed") = e.allowed());
      PyErr_SetObject(cls.ptr(), err.ptr());
    } catch (const SimulationError& e) {
      const auto& r = e.report();
      py::object cls = py::module_::import("fracsph.errors").attr("SimulationError");
      py::dict rep;
      rep["kind"] = r.kind;
      rep["rank"] = r.rank;
      rep["step"] = r.step;
      rep["time"] = r.time;
      rep["particle_id"] = r.particle_id;
      rep["field"] = r.field;
      rep["value"] = r.value;
      rep["detail"] = r.detail;
      py::object err = cls(e.what(), rep);
      PyErr_SetObject(cls.ptr(), err.ptr());
    }
  });

  m.def("case_schema", []() { return case_schema().dump(); }, "The case schema as a JSON string.");
  m.def(
      "validate_section",
      [](const std::string& section, const std::string& json) { validate_section(section, Json::parse(json)); },
      py::arg("section"), py::arg("json"));
  m.def(
      "normalize_case", [](const std::string& json) { return parse_case(Json::parse(json)).source.dump(); },
      "Validates a case document and returns it with every default filled in.");
  m.def(
      "save_case",
      [](const std::string& path, const std::string& json, py::array_t<double> position, py::array_t<double> velocity,
         py::array_t<double> mass, py::array_t<double> density, py::array_t<std::uint64_t> id,
         py::array_t<std::uint8_t> kind, py::object normal, py::object depth, py::object s_sf) {
        save_case(path, Json::parse(json),
                  to_initial(position, velocity, mass, density, id, kind, normal, depth, s_sf));
      },
      py::arg("path"), py::arg("case_json"), py::arg("position"), py::arg("velocity"), py::arg("mass"),
      py::arg("density"), py::arg("id"), py::arg("kind"), py::arg("normal") = py::none(), py::arg("depth") = py::none(),
      py::arg("s_sf") = py::none());
  m.def("load_case", [](const std::string& path) {
    auto [c, init] = load_case(path);
    return py::make_tuple(c.source.dump(), initial_to_dict(init));
  });
  m.def("read_particles", [](const std::string& path) { return initial_to_dict(read_particles(path)); });
  m.def(
      "run_case_file",
      [](const std::string& case_path, const std::string& out_dir, std::int64_t steps, double t_end,
         const std::string& restart, double walltime_s, bool quiet, bool verbose, const std::string& program,
         py::object comm) {
        RunRequest r;
        r.case_path = case_path, r.out_dir = out_dir, r.steps = steps, r.t_end = t_end, r.restart = restart;
        r.walltime_s = walltime_s, r.quiet = quiet, r.verbose = verbose, r.program = program;
        auto c = communicator_of(comm);
        // SIGINT and SIGTERM are the run procedure's while it runs (a checkpoint, then exit 0, as
        // under fracsph-run); Python's handlers are back when it returns.
        py::gil_scoped_release release;
        return run_case_file(r, c);
      },
      py::arg("case_path"), py::arg("out_dir") = "", py::arg("steps") = -1, py::arg("t_end") = -1.0,
      py::arg("restart") = "", py::arg("walltime_s") = std::numeric_limits<double>::infinity(),
      py::arg("quiet") = false, py::arg("verbose") = false, py::arg("program") = "fracsph run",
      py::arg("comm") = py::none(),
      "The run procedure of both front ends (app/run_case.hpp): load, override, start or restart, run, "
      "checkpoint on an early stop; returns 0, raises CaseError / SimulationError");
  m.def("set_threads", [](int n) { omp_set_num_threads(n); });
  m.def("get_threads", []() { return omp_get_max_threads(); });
  m.attr("built_with_mpi") = built_with_mpi();
  m.def(
      "restart_engine",
      [](const std::string& case_json, const std::string& restart, py::object comm) {
        std::vector<std::string> notes;
        std::unique_ptr<Engine> e;
        auto c = communicator_of(comm);
        {
          py::gil_scoped_release release;
          e = restart_engine(parse_case(Json::parse(case_json)), restart, notes, c);
        }
        return py::make_tuple(std::move(e), notes);
      },
      py::arg("case_json"), py::arg("restart"), py::arg("comm") = py::none(),
      "(Engine, notes): continue case_json from 'latest' or a checkpoint file (io/checkpoint.hpp)");
  m.def(
      "checkpoint_case",
      [](const std::string& restart, const std::string& directory) {
        // What a Python-composed run needs before it continues: which file, and the case it was
        // written with (its physics carries set_viscosity's changes). Read and checksum-verified;
        // the case completed with today's defaults, as restart_engine compares it.
        std::vector<std::string> notes;
        std::string path = restart, case_json;
        {
          py::gil_scoped_release release;
          if (restart == "latest") path = find_latest_checkpoint(directory, notes);
          if (!path.empty()) case_json = parse_case(Json::parse(read_checkpoint_file(path).case_json)).source.dump();
        }
        return py::make_tuple(path, case_json, notes);
      },
      py::arg("restart"), py::arg("directory") = "",
      "(path, case_json, notes) of 'latest' (the newest usable checkpoint in directory/checkpoints; "
      "path '' if there is none) or of a checkpoint file");

  py::class_<Engine>(m, "Engine")
      .def(py::init([](const std::string& json, py::array_t<double> position, py::array_t<double> velocity,
                       py::array_t<double> mass, py::array_t<double> density, py::array_t<std::uint64_t> id,
                       py::array_t<std::uint8_t> kind, py::object normal, py::object depth, py::object s_sf,
                       py::object comm) {
             Case c = parse_case(Json::parse(json));
             auto init = to_initial(position, velocity, mass, density, id, kind, normal, depth, s_sf);
             auto cm = communicator_of(comm);
             py::gil_scoped_release release;
             return std::make_unique<Engine>(std::move(c), init, cm);
           }),
           py::arg("case_json"), py::arg("position"), py::arg("velocity"), py::arg("mass"), py::arg("density"),
           py::arg("id"), py::arg("kind"), py::arg("normal") = py::none(), py::arg("depth") = py::none(),
           py::arg("s_sf") = py::none(), py::arg("comm") = py::none(),
           "comm: an mpi4py communicator (every rank passes all particles; each keeps its share), or None")
      .def("step", &Engine::step, py::call_guard<py::gil_scoped_release>())
      .def(
          "run_steps", [](Engine& e, std::int64_t n) { run_interruptible(e, [&] { e.run_steps(n); }); }, py::arg("n"),
          "n steps; Ctrl-C stops at the end of a step and raises KeyboardInterrupt")
      .def(
          "run_until",
          [](Engine& e, double t_end, std::int64_t max_steps) {
            run_interruptible(e, [&] { e.run_until(t_end, max_steps); });
          },
          py::arg("t_end"), py::arg("max_steps") = -1,
          "to time t_end (at most max_steps steps); Ctrl-C stops at the end of a step and raises KeyboardInterrupt")
      .def("finish_output", &Engine::finish_output, py::call_guard<py::gil_scoped_release>())
      .def(
          "run", [](Engine& e) { run_interruptible(e, [&] { e.run(); }); },
          "the case's time control; Ctrl-C stops at the end of a step and raises KeyboardInterrupt")
      .def("write_checkpoint", &Engine::write_checkpoint, py::call_guard<py::gil_scoped_release>(),
           "Writes a restart checkpoint into OUT/checkpoints; returns its path")
      .def_property_readonly("stopped_early", &Engine::stopped_early)
      .def_property_readonly("stop_reason", &Engine::stop_reason)
      .def("write_frame", &Engine::write_frame, py::call_guard<py::gil_scoped_release>())
      .def(
          "fluid", [](const Engine& e, const std::string& f) { return field_of(e.fluid(), f); }, py::arg("field"),
          "A field of this rank's fluid particles (store order)")
      .def(
          "gather_fluid",
          [](const Engine& e, const std::vector<std::string>& fields) {
            ParticleStore all;
            {
              py::gil_scoped_release release;
              all = e.gather_fluid();
            }
            py::dict d;
            if (e.rank() == 0)
              for (const auto& f : fields) d[py::str(f)] = field_of(all, f);
            return d;
          },
          py::arg("fields"), "Collective: {field: array} of every rank's fluid sorted by id, on rank 0 ({} elsewhere)")
      .def_property_readonly("ranks", &Engine::ranks)
      .def_property_readonly("rank", &Engine::rank)
      .def_property_readonly("fluid_count", &Engine::fluid_count, "fluid particles on all ranks")
      .def_property_readonly("imbalance", &Engine::imbalance, "max/mean work over ranks at the last list rebuild")
      .def_property_readonly("imbalance_after_balance", &Engine::imbalance_after_balance)
      .def_property_readonly("rebalances", &Engine::rebalances)
      .def_property_readonly("remote_ghosts", &Engine::remote_ghosts)
      .def_property_readonly(
          "agitation", &Engine::agitation,
          "u'/u_c of the agitation watch (a ~200-step exponential mean): RMS velocity of fluid "
          "particles relative to the kernel mean of their neighbours', over sqrt(sigma_pair / (rho0 dx))")
      .def_property_readonly("collapsed_fraction", &Engine::collapsed_fraction,
                             "fraction of the fluid with a neighbour closer than neighbors.collapse_distance_over_dx "
                             "at the last check, every neighbors.watch_every_steps steps (pairing watch)")
      .def_property_readonly("mach", &Engine::mach,
                             "max |v| / c0 over the fluid at the last check of the Mach watch (every "
                             "neighbors.watch_every_steps steps)")
      .def_property_readonly("max_mach", &Engine::max_mach,
                             "the largest Mach number the watch has seen since this engine started")
      .def(
          "walls", [](const Engine& e, const std::string& f) { return field_of(e.walls(), f); }, py::arg("field"))
      .def(
          "set_fluid_velocity",
          [](Engine& e, py::array_t<double, py::array::c_style | py::array::forcecast> v) {
            if (v.ndim() != 2 || v.shape(1) != 3)
              throw CaseError("velocity", "shape", "(n, 3)", "set_fluid_velocity: expected an (n, 3) array");
            e.set_fluid_velocity(v.data(), static_cast<std::size_t>(v.shape(0)));
          },
          py::arg("velocity"), "Replaces every fluid velocity (store order, as fluid('velocity') returns it)")
      .def("set_viscosity", &Engine::set_viscosity, py::arg("mu"),
           "Changes the dynamic viscosity [Pa s] from the next step on; the case (and checkpoints) record it")
      .def_property_readonly("time", &Engine::time)
      .def_property_readonly("dt", &Engine::dt)
      .def_property_readonly("step_count", &Engine::step_count)
      .def_property_readonly("dt_limit", &Engine::dt_limit)
      .def_property_readonly("n_fluid", [](const Engine& e) { return e.fluid().n_owned(); })
      .def_property_readonly("n_walls", [](const Engine& e) { return e.walls().n_owned(); })
      .def_property_readonly("active_walls", &Engine::active_walls)
      .def_property_readonly("list_rebuilds", &Engine::list_rebuilds)
      .def_property_readonly("bounce_backs", &Engine::bounce_backs)
      .def(
          "outflow",
          [](const Engine& e) {
            const auto& o = e.outflow();
            py::dict d;
            for (int f = 0; f < 6; ++f) {
              py::dict face;
              face["particles"] = o.particles[f];
              face["mass_kg"] = o.mass[f];
              d[Engine::Outflow::kFaceNames[f]] = face;
            }
            d["particles"] = o.total_particles();
            d["mass_kg"] = o.total_mass();
            return d;
          },
          "Fluid that has left through the outflow faces (domain.outflow_lower / outflow_upper) so far, on all "
          "ranks: {'x-': {'particles', 'mass_kg'}, ..., 'z+': {...}, 'particles': total, 'mass_kg': total}")
      .def(
          "inlets",
          [](const Engine& e) {
            const Inlets& in = e.inlets();
            py::list out;
            for (std::size_t k = 0; k < in.size(); ++k) {
              const InletState& st = in.state(k);
              const double m = in.particle_mass();
              py::dict d;
              d["kind"] = in.params(k).kind == InletParams::Kind::tube ? "tube" : "area";
              d["flow_rate_m3_s"] = in.params(k).flow_rate;
              d["speed_m_s"] = in.speed(k);
              d["sites"] = in.sites(k);
              d["particle_mass_kg"] = m;
              d["due_mass_kg"] = st.due_mass;
              d["emitted"] = st.emitted;
              d["injected_mass_kg"] = static_cast<double>(st.emitted) * m;
              d["backlog_kg"] = st.due_mass - static_cast<double>(st.emitted) * m;
              d["blocked_steps"] = st.blocked_steps;
              out.append(d);
            }
            return out;
          },
          "Per inlet (case order), the same on every rank: kind, flow_rate_m3_s, speed_m_s, sites (tube), "
          "particle_mass_kg, due_mass_kg (rho0 Q (t - start), times the rate noise), emitted, injected_mass_kg, "
          "backlog_kg (due but not yet in: the mouth was blocked), blocked_steps")
      .def(
          "scale",
          [](const Engine& e) {
            // The digital scale's rows as columns (output.scale_every; empty without it).
            const auto& rows = e.mass_ledger().rows();
            const std::string columns = MassLedger::kColumns;
            py::dict d;
            std::size_t c = 0;
            for (std::size_t a = 0, b; a <= columns.size(); a = b + 1, ++c) {
              b = columns.find(',', a);
              if (b == std::string::npos) b = columns.size();
              py::array_t<double> col(static_cast<py::ssize_t>(rows.size()));
              auto w = col.mutable_unchecked<1>();
              for (std::size_t r = 0; r < rows.size(); ++r) w(static_cast<py::ssize_t>(r)) = rows[r][c];
              d[py::str(columns.substr(a, b - a))] = col;
            }
            return d;
          },
          "The digital scale (output.scale_every): {column: array} with time_s, outflow_kg, outflow_read_ml "
          "(as a balance of output.scale_resolution_ml reads it), injected_kg, fluid_in_scene_kg, "
          "mass_balance_error_kg")
      .def(
          "mass_balance_error", [](const Engine& e) { return e.mass_ledger().balance_error(); },
          "M(0) + injected - in the scene - out through the outflow faces [kg], on all ranks (collective)")
      .def_property_readonly("pair_force_pairs", &Engine::pair_force_pairs)
      .def(
          "pair_virial_per_particle",
          [](const Engine& e) {
            auto v = e.pair_virial_per_particle();
            py::array_t<double> a({static_cast<py::ssize_t>(v.size() / 3), static_cast<py::ssize_t>(3)});
            std::copy(v.begin(), v.end(), a.mutable_data());
            return a;
          },
          "(1/2) sum_j r_ij,a F_ij,a of the pair force per fluid particle [J], shape (n, 3): the xx, yy, zz "
          "components (order of fluid('id')); the sum over axis 1 is the (1/2) r . F of the pressure")
      .def(
          "pressure_virial_per_particle",
          [](const Engine& e) {
            auto v = e.pressure_virial_per_particle();
            py::array_t<double> a({static_cast<py::ssize_t>(v.size() / 3), static_cast<py::ssize_t>(3)});
            std::copy(v.begin(), v.end(), a.mutable_data());
            return a;
          },
          "(1/2) sum_j r_ij,a F_ij,a of the SPH pressure force per fluid particle [J], shape (n, 3) (xx, yy, zz)")
      .def(
          "virial",
          [](const Engine& e) {
            auto v = e.virial();
            py::dict d;
            d["pressure"] = py::make_tuple(v.pressure[0], v.pressure[1], v.pressure[2]);
            d["pair"] = py::make_tuple(v.pair[0], v.pair[1], v.pair[2]);
            return d;
          },
          "Virial sums over fluid pairs, sum r_a F_a [J], for the SPH pressure force and the pair force")
      .def("pair_force_estimates",
           [](const Engine& e) {
             auto est = e.pair_force_estimates();
             py::dict d;
             d["sigma_pair_n_m"] = est[0];
             d["cohesive_pressure_pa"] = est[1];
             return d;
           })
      .def(
          "compressibility",
          [](const Engine& e) {
            const auto c = e.compressibility();
            py::dict d;
            d["kinetic"] = c.kinetic;
            d["hydrostatic"] = c.hydrostatic;
            d["capillary"] = c.capillary;
            d["worst"] = c.worst();
            d["sigma_n_m"] = c.sigma;
            d["radius_m"] = c.radius;
            d["height_m"] = c.height;
            return d;
          },
          "Expected |d rho|/rho of this c0 in this scene, per term (v^2, g L, 2 sigma/(rho0 R), over c0^2; "
          "physics.md s5), with the sigma [N/m], drop radius R [m] and height L [m] it used. Collective under MPI")
      .def(
          "solid_fraction",
          [](Engine& e) {
            auto v = e.solid_fraction();
            return py::array_t<double>(static_cast<py::ssize_t>(v.size()), v.data());
          },
          "phi_s = n^s / n_0 of every fluid particle (order of fluid('id'))")
      .def_property_readonly("next_id", &Engine::next_id)
      .def_property_readonly("case_json", [](const Engine& e) { return e.config().source.dump(); })
      .def("mean_neighbours", &Engine::mean_neighbours)
      .def("bytes", &Engine::bytes)
      .def("dt_limits",
           [](const Engine& e) {
             auto l = e.dt_limits();
             py::dict d;
             d["acoustic"] = l[0];
             d["viscous"] = l[1];
             d["force"] = l[2];
             d["capillary"] = l[3];
             d["contact-line"] = l[4];
             d["core"] = l[5];
             return d;
           })
      .def("set_quiet", &Engine::set_quiet)
      .def("phase_times",
           [](const Engine& e) {
             const auto& t = e.phase_times();
             py::dict d;
             d["neighbors"] = t.neighbors;
             d["density"] = t.density;
             d["forces"] = t.forces;
             d["cohesion"] = t.cohesion;
             d["walls"] = t.walls;
             d["integration"] = t.integration;
             d["output"] = t.output;
             d["communication"] = t.communication;
             d["inlets"] = t.inlets;
             d["ledger"] = t.ledger;
             d["shifting"] = t.shifting;
             return d;
           })
      .def("reset_phase_times", &Engine::reset_phase_times);
}
