// pcmpc._core: the Python binding of the hierarchy API (load, controllers, runs, sets, campaigns)
// and of the set computations. The Python package pcmpc (python/pcmpc/__init__.py) wraps it.
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "autodesign/autodesign.hpp"
#include "campaign/montecarlo.hpp"
#include "config/hierarchy.hpp"
#include "io/files.hpp"
#include "io/report_json.hpp"
#include "io/run_json.hpp"
#include "json/json.hpp"
#include "model/model.hpp"
#include "plugin/registry.hpp"
#include "sets/controllable.hpp"
#include "sets/invariant.hpp"
#include "sets/mrpi.hpp"
#include "sets/polytope.hpp"
#include "sim/closed_loop.hpp"
#include "util/error.hpp"

namespace py = pybind11;
using namespace pcmpc;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

// JSON values cross as JSON text: exact for everything JSON can hold.
py::object toPython(const nlohmann::json& j) { return py::module_::import("json").attr("loads")(j.dump()); }
nlohmann::json fromPython(const py::handle& o) {
  return nlohmann::json::parse(py::module_::import("json").attr("dumps")(o).cast<std::string>());
}

struct Hierarchy;

// One controller of a loaded hierarchy, stepped by the user's own loop.
struct PyController {
  std::shared_ptr<Hierarchy> owner;
  hierarchy::StackController* c = nullptr;
  hierarchy::StepRecord rec;
  long k = 0;
};

struct PyResult {
  sim::RunResult run;
  std::vector<std::string> levels;  ///< per-level column names (Controller::stats order)
  std::vector<plugin::LoadedPlugin> plugins;  ///< the libraries the hierarchy loaded (summary.json's "plugins")
};

struct Hierarchy {
  nlohmann::json config;
  std::string base;
  config::Setup setup;
  std::vector<std::string> names;
  hierarchy::StackController& controller(const std::string& name) {
    for (auto& c : setup.controllers)
      if (c.name == name) return *c.controller;
    std::string known;
    for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
    throw py::key_error("no controller '" + name + "' in this hierarchy (it has " + known + ")");
  }
};

std::shared_ptr<Hierarchy> load(const nlohmann::json& cfg, const std::string& base, const std::vector<std::string>& only,
                                bool allowFilePluginPaths) {
  auto h = std::make_shared<Hierarchy>();
  h->config = cfg;
  h->base = base;
  {
    py::gil_scoped_release release;
    config::LoadOptions o;
    o.allowFilePluginPaths = allowFilePluginPaths;
    h->setup = config::loadSetup(cfg, base, only, o);
    // as `pcmpc run` and `validate`: x0 outside a controller's feasible region is a start-up warning
    for (const auto& w : config::checkInitialState(h->setup)) {
      spdlog::warn("{}", w);
      h->setup.warnings.push_back(w);
    }
  }
  for (const auto& c : h->setup.controllers) h->names.push_back(c.name);
  return h;
}

std::vector<std::string> levelNames(const hierarchy::Controller& c) {
  std::vector<std::string> out;
  for (const auto& st : c.stats()) out.push_back(st.name);
  return out;
}

py::dict recordDict(const hierarchy::StepRecord& r) {
  py::dict d;
  d["k"] = r.k;
  d["phase"] = r.phaseName();
  d["active_parents"] = r.activeParents;
  d["u"] = r.u;
  d["z"] = r.z;
  d["parent_z"] = r.parentZ;
  d["level_ms"] = r.levelMs;
  d["tube_violation"] = r.tubeViolation;
  d["total_ms"] = r.totalMs;
  d["async_wait_ms"] = r.asyncWaitMs;
  return d;
}

py::dict statsDict(const hierarchy::LevelStats& s) {
  py::dict d;
  d["name"] = s.name;
  d["solves"] = s.solves;
  d["infeasible"] = s.infeasible;
  d["fallbacks"] = s.fallbacks;
  d["deadline_fallbacks"] = s.deadlineFallbacks;
  d["tube_violations"] = s.tubeViolations;
  d["max_tube_violation"] = s.maxTubeViolation;
  d["solve_ms"] = s.solveMs;
  d["iterations"] = s.iterations;
  return d;
}

// One level's sets as the design built them (hierarchy::LevelSpec).
py::dict levelSets(const hierarchy::LevelSpec& s) {
  py::dict d;
  d["name"] = s.name;
  d["tube"] = s.tube.polytope;
  d["state_set"] = s.X;
  d["input_set"] = s.V;
  d["terminal_set"] = s.terminal ? py::cast(*s.terminal) : py::none();
  d["K"] = s.K;
  d["horizon"] = s.horizon;
  d["target"] = s.target;
  d["tube_guarantee"] = tube::toString(s.tube.guarantee.state);
  d["tube_guarantee_note"] = s.tube.guarantee.note;
  return d;
}

// A model written in Python (the slow path): f(x, u) -> x+, optionally jacobian(x, u) -> (Fx, Fu);
// without one, central finite differences of f. Every evaluation takes the GIL.
class PyModel final : public model::Model {
 public:
  PyModel(std::string name, py::function f, py::object jacobian, Eigen::Index nx, Eigen::Index nu, double Ts,
          std::optional<model::LinearStructure> structure)
      : name_(std::move(name)), f_(std::move(f)), jac_(std::move(jacobian)), nx_(nx), nu_(nu), Ts_(Ts), structure_(std::move(structure)) {}
  ~PyModel() override {
    if (!Py_IsInitialized()) {  // the interpreter is gone: the references go with it
      f_.release();
      jac_.release();
      return;
    }
    py::gil_scoped_acquire gil;
    f_ = py::function();
    jac_ = py::object();
  }
  Eigen::Index nx() const override { return nx_; }
  Eigen::Index nu() const override { return nu_; }
  std::string name() const override { return name_; }
  double samplingTime() const override { return Ts_; }
  std::optional<model::LinearStructure> structure() const override { return structure_; }
  model::JacobianKind jacobianKind() const override {
    return hasJacobian() ? model::JacobianKind::Analytic : model::JacobianKind::FiniteDifference;
  }
  void calc(model::ModelData& d, const VectorXd& x, const VectorXd& u) const override {
    py::gil_scoped_acquire gil;
    d.xnext = shaped<VectorXd>(call(f_, x, u, "f"), nx_, 1, "f(x, u)");
  }
  void calcDiff(model::ModelData& d, const VectorXd& x, const VectorXd& u) const override {
    if (!hasJacobian()) return finiteDifferences(d, x, u);
    calc(d, x, u);
    py::gil_scoped_acquire gil;
    const py::object r = call(jac_, x, u, "jacobian");
    py::tuple t;
    try {
      t = r.cast<py::tuple>();
    } catch (const py::cast_error&) {
      throw ShapeError(name_ + ": jacobian(x, u) must return a tuple (Fx, Fu)");
    }
    if (t.size() != 2) throw ShapeError(name_ + ": jacobian(x, u) must return a tuple (Fx, Fu), got " + std::to_string(t.size()) + " items");
    d.Fx = shaped<MatrixXd>(t[0], nx_, nx_, "Fx");
    d.Fu = shaped<MatrixXd>(t[1], nx_, nu_, "Fu");
  }

 private:
  bool hasJacobian() const { return jac_ && !jac_.is_none(); }
  py::object call(const py::object& fn, const VectorXd& x, const VectorXd& u, const char* what) const {
    try {
      return fn(x, u);
    } catch (py::error_already_set& e) {
      throw Error(name_ + ": the Python " + what + " raised " + e.what());
    }
  }
  template <class T>
  T shaped(const py::handle& o, Eigen::Index rows, Eigen::Index cols, const char* what) const {
    T v;
    try {
      v = o.cast<T>();
    } catch (const py::cast_error&) {
      throw ShapeError(name_ + ": " + what + " must be an array of numbers (" + std::to_string(rows) + " x " + std::to_string(cols) + ")");
    }
    if (v.rows() != rows || v.cols() != cols)
      throw ShapeError(name_ + ": " + what + " is " + std::to_string(v.rows()) + " x " + std::to_string(v.cols()) + ", expected " +
                       std::to_string(rows) + " x " + std::to_string(cols));
    if (!v.allFinite()) throw Error(name_ + ": " + what + " is not finite");
    return v;
  }
  std::string name_;
  py::function f_;
  py::object jac_;
  Eigen::Index nx_, nu_;
  double Ts_;
  std::optional<model::LinearStructure> structure_;
};

// A model (a plugin, or one registered from Python) evaluated from Python.
struct PyModelHandle {
  std::shared_ptr<plugin::Registry> registry;  // keeps the plugin's library loaded
  std::shared_ptr<model::Model> m;
};

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "pcmpc: Parent-Child tube MPC hierarchies (C++ core)";
  // the command's logging: warnings and errors on stderr, "[warning] ..." (pcmpc.set_log_level for more)
  if (!spdlog::get("pcmpc")) spdlog::set_default_logger(spdlog::stderr_color_mt("pcmpc"));
  spdlog::set_pattern("[%l] %v");
  spdlog::set_level(spdlog::level::warn);
  m.def(
      "set_log_level",
      [](const std::string& level) {
        const auto l = spdlog::level::from_str(level);
        if (l == spdlog::level::off && level != "off")
          throw py::value_error("set_log_level: '" + level + "' is none of trace, debug, info, warning, error, critical, off");
        spdlog::set_level(l);
      },
      py::arg("level"), "how much pcmpc logs to stderr: trace, debug, info, warning (the default), error, off");

  // Errors: pcmpc::ConfigError -> pcmpc.ConfigError (with .pointer), other pcmpc errors -> pcmpc.Error.
  static py::exception<Error> error(m, "Error", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const ConfigError& e) {
      py::object cls = py::module_::import("pcmpc").attr("ConfigError");
      py::object err = cls(e.pointer(), e.what());
      PyErr_SetObject(cls.ptr(), err.ptr());
    } catch (const Error& e) {
      error(e.what());
    }
  });

  py::class_<sets::Polytope>(m, "Polytope", "The polytope {x : H x <= h}.")
      .def(py::init<MatrixXd, VectorXd>(), py::arg("H"), py::arg("h"))
      .def_static("box", &sets::Polytope::box, py::arg("lower"), py::arg("upper"))
      .def_static("hull", [](const MatrixXd& V) { return sets::Polytope::hull(V.transpose()); }, py::arg("V"),
                  "convex hull of the points in the rows of V")
      .def_property_readonly("H", &sets::Polytope::H)
      .def_property_readonly("h", &sets::Polytope::h)
      .def_property_readonly("dim", &sets::Polytope::dim)
      .def("contains", py::overload_cast<const VectorXd&, double>(&sets::Polytope::contains, py::const_), py::arg("x"),
           py::arg("tol") = sets::kSetTolerance)
      .def("contains_set", py::overload_cast<const sets::Polytope&, double>(&sets::Polytope::contains, py::const_),
           py::arg("other"), py::arg("tol") = sets::kSetTolerance)
      .def("support", &sets::Polytope::support, py::arg("d"), "max d'x over the set (an LP)")
      .def("distance", &sets::Polytope::distance, py::arg("x"), "max_i (H_i x - h_i) / |H_i|, <= 0 inside")
      .def("vertices", [](const sets::Polytope& p) -> MatrixXd { return p.vertices().transpose(); },
           "one vertex per row (cddlib; bounded sets of low dimension)")
      .def("vertices_2d", [](const sets::Polytope& p) -> MatrixXd { return p.vertices2dOrdered().transpose(); },
           "2-D: the vertices counter-clockwise around the polygon, one per row")
      .def("bounding_box", &sets::Polytope::boundingBox)
      .def("is_empty", &sets::Polytope::isEmpty, py::arg("tol") = sets::kSetTolerance)
      .def("is_bounded", &sets::Polytope::isBounded)
      .def("intersect", &sets::Polytope::intersect)
      .def("minkowski", &sets::Polytope::minkowskiSum, "Minkowski sum")
      .def("pontryagin", [](const sets::Polytope& a, const sets::Polytope& b) { return a.pontryagin(b); },
           "Pontryagin difference a (-) b")
      .def("image", py::overload_cast<const MatrixXd&>(&sets::Polytope::image, py::const_))
      .def("translate", &sets::Polytope::translate)
      .def("remove_redundant", &sets::Polytope::removeRedundant, py::arg("tol") = 1e-9)
      .def("__repr__", [](const sets::Polytope& p) { return "<pcmpc.Polytope " + p.describe() + ">"; });

  py::module_ s = m.def_submodule("sets", "set computations");
  s.def(
      "mrpi",
      [](const MatrixXd& AK, const sets::Polytope& W, double epsilon) {
        sets::MrpiOptions o;
        o.epsilon = epsilon;
        return sets::MrpiOuter(AK, W, o).polytope();
      },
      py::arg("A_K"), py::arg("W"), py::arg("epsilon") = 1e-4,
      "outer epsilon-approximation of the minimal robust positively invariant set of x+ = A_K x + w");
  s.def(
      "max_invariant",
      [](const MatrixXd& AK, const sets::Polytope& C) { return sets::maxPositiveInvariant(AK, C).set; }, py::arg("A_K"),
      py::arg("C"), "maximal positively invariant set of x+ = A_K x inside C");
  s.def(
      "ray_shoot",
      [](const MatrixXd& A, const MatrixXd& B, int N, const sets::Polytope& X, const sets::Polytope& U,
         std::optional<sets::Polytope> terminal, std::optional<sets::Polytope> tube, const VectorXd& x0, const VectorXd& d,
         int blocking) {
        sets::LinearMpcSpec spec{A, B, N, blocking, X, U, terminal, tube};
        const sets::RayResult r = sets::rayShoot(spec, x0, d);
        return py::make_tuple(r.t, r.feasible, r.capped);
      },
      py::arg("A"), py::arg("B"), py::arg("N"), py::arg("X"), py::arg("U"), py::arg("terminal") = py::none(),
      py::arg("tube") = py::none(), py::arg("x0"), py::arg("d"), py::arg("blocking") = 1,
      "largest t >= 0 with x0 + t d feasible for the linear tube MPC problem (one LP): (t, feasible, capped)");
  s.def("minkowski", [](const sets::Polytope& a, const sets::Polytope& b) { return a.minkowskiSum(b); }, py::arg("P"),
        py::arg("Q"), "Minkowski sum P (+) Q");
  s.def("pontryagin", [](const sets::Polytope& a, const sets::Polytope& b) { return a.pontryagin(b); }, py::arg("P"),
        py::arg("Q"), "Pontryagin difference P (-) Q = {x : x + Q in P}");

  py::class_<PyController, std::shared_ptr<PyController>>(m, "Controller", "A controller of a loaded hierarchy.")
      .def_property_readonly("name", [](const PyController& c) { return c.c->name(); })
      .def_property_readonly("levels", [](const PyController& c) { return levelNames(*c.c); })
      .def("reset", [](PyController& c) {
        c.c->reset();
        c.k = 0;
      })
      .def(
          "step",
          [](PyController& c, const VectorXd& x, std::optional<long> k) {
            if (x.size() != c.owner->setup.system.model->nx())
              throw ShapeError("step: x has " + std::to_string(x.size()) + " entries, the system has " +
                               std::to_string(c.owner->setup.system.model->nx()) + " states");
            if (k) c.k = *k;
            {
              py::gil_scoped_release release;
              c.c->step(c.k, x, c.rec);
            }
            ++c.k;
            return c.rec.u;
          },
          py::arg("x"), py::arg("k") = py::none(),
          "one step at time k (default: the step after the last) from the measured state x; returns u")
      .def_property_readonly("record", [](const PyController& c) { return recordDict(c.rec); },
                             "the last step: phase, nominal states, the Parents' nominal states, solve times")
      .def_property_readonly("plans",
                             [](const PyController& c) {
                               py::list out;
                               for (const auto& p : c.c->plans()) out.append(py::dict(py::arg("k0") = p.k0, py::arg("z") = p.z, py::arg("v") = p.v));
                               return out;
                             },
                             "each level's plan after the last step (index 0 = Child): k0, z (n x N+1), v (m x N)")
      .def_property_readonly("stats",
                             [](const PyController& c) {
                               py::list out;
                               for (const auto& st : c.c->stats()) out.append(statsDict(st));
                               return out;
                             })
      .def("sets", [](const PyController& c) {
        py::list levels;
        for (int l = c.c->numLevels() - 1; l >= 0; --l) levels.append(levelSets(c.c->level(l).spec()));
        py::dict d;
        d["levels"] = levels;  // top first, as in the hierarchy file
        d["secondary"] = c.c->secondary() ? py::object(levelSets(c.c->secondary()->spec())) : py::none();
        return d;
      });

  py::class_<PyResult, std::shared_ptr<PyResult>>(m, "Result", "A closed-loop run of one controller.")
      .def_property_readonly("controller", [](const PyResult& r) { return r.run.summary.controller; })
      .def_property_readonly("complete", [](const PyResult& r) { return r.run.summary.complete; })
      .def_property_readonly("error", [](const PyResult& r) { return r.run.summary.error; })
      .def_property_readonly("x", [](const PyResult& r) { return r.run.x.leftCols(static_cast<Eigen::Index>(r.run.steps.size()) + 1).eval(); },
                             "states, n x (steps + 1)")
      .def_property_readonly("u",
                             [](const PyResult& r) {
                               const Eigen::Index m = r.run.steps.empty() ? 0 : r.run.steps.front().u.size();
                               MatrixXd u(m, static_cast<Eigen::Index>(r.run.steps.size()));
                               for (size_t k = 0; k < r.run.steps.size(); ++k) u.col(static_cast<Eigen::Index>(k)) = r.run.steps[k].u;
                               return u;
                             },
                             "applied inputs, m x steps")
      .def_property_readonly("z",
                             [](const PyResult& r) {
                               MatrixXd z(r.run.x.rows(), static_cast<Eigen::Index>(r.run.steps.size()));
                               for (size_t k = 0; k < r.run.steps.size(); ++k) z.col(static_cast<Eigen::Index>(k)) = r.run.steps[k].z;
                               return z;
                             },
                             "the Child's (or secondary's) nominal states, n x steps")
      .def_property_readonly("stage_cost",
                             [](const PyResult& r) {
                               VectorXd c(static_cast<Eigen::Index>(r.run.steps.size()));
                               for (size_t k = 0; k < r.run.steps.size(); ++k) c(static_cast<Eigen::Index>(k)) = r.run.steps[k].stageCost;
                               return c;
                             })
      .def_property_readonly("step_ms",
                             [](const PyResult& r) {
                               VectorXd c(static_cast<Eigen::Index>(r.run.steps.size()));
                               for (size_t k = 0; k < r.run.steps.size(); ++k) c(static_cast<Eigen::Index>(k)) = r.run.steps[k].totalMs;
                               return c;
                             })
      .def_property_readonly("phases",
                             [](const PyResult& r) {
                               std::vector<std::string> p;
                               for (const auto& st : r.run.steps) p.push_back(st.phaseName());
                               return p;
                             })
      .def_property_readonly("summary",
                             [](const PyResult& r) {
                               nlohmann::json j = io::toJson(r.run.summary);
                               j["plugins"] = io::toJson(r.plugins);
                               return toPython(j);
                             },
                             "the run's summary, the same as summary.json")
      .def("save", [](const PyResult& r, const std::string& dir) { io::writeResults(dir, r.run, r.levels, r.plugins); }, py::arg("directory"),
           "writes DIRECTORY/<controller>/{summary.json,trajectory.csv}, as `pcmpc run`");

  py::class_<Hierarchy, std::shared_ptr<Hierarchy>>(m, "Hierarchy", "A loaded and designed hierarchy file.")
      .def_property_readonly("names", [](const Hierarchy& h) { return h.names; })
      .def("controller",
           [](const std::shared_ptr<Hierarchy>& h, const std::string& name) {
             auto c = std::make_shared<PyController>();
             c->owner = h;
             c->c = &h->controller(name);
             return c;
           })
      .def_property_readonly("x0", [](const Hierarchy& h) { return h.setup.simulation.x0; })
      .def_property_readonly("steps", [](const Hierarchy& h) { return h.setup.simulation.steps; })
      .def_property_readonly("sampling_time", [](const Hierarchy& h) { return h.setup.system.model->samplingTime(); })
      .def_property_readonly("X", [](const Hierarchy& h) { return h.setup.system.X; })
      .def_property_readonly("U", [](const Hierarchy& h) { return h.setup.system.U; })
      .def_property_readonly("W", [](const Hierarchy& h) { return h.setup.system.W; })
      .def_property_readonly("warnings", [](const Hierarchy& h) { return h.setup.warnings; })
      .def("sets_report", [](const Hierarchy& h) { return toPython(config::setsReport(h.setup)); }, "sets.json as a dict")
      .def(
          "run",
          [](const std::shared_ptr<Hierarchy>& h, const std::string& name, std::optional<MatrixXd> w) {
            const config::Setup& s = h->setup;
            hierarchy::StackController& c = h->controller(name);
            const MatrixXd dist = w ? *w : sim::makeDisturbance(s.simulation.disturbance, s.system.W, s.simulation.steps, s.baseDirectory);
            if (dist.rows() != s.system.model->nx())
              throw ShapeError("run: the disturbance has " + std::to_string(dist.rows()) + " rows, the system has " +
                               std::to_string(s.system.model->nx()) + " states");
            auto r = std::make_shared<PyResult>();
            {
              py::gil_scoped_release release;
              r->run = sim::runClosedLoop(c, s.system, s.simulation.x0, dist);
            }
            r->levels = levelNames(c);
            r->plugins = s.registry->loaded();
            return r;
          },
          py::arg("controller"), py::arg("disturbance") = py::none(),
          "a closed-loop run of one controller on the file's disturbance (or on `disturbance`, n x steps)")
      .def("disturbance", [](const Hierarchy& h) {
        const config::Setup& s = h.setup;
        return sim::makeDisturbance(s.simulation.disturbance, s.system.W, s.simulation.steps, s.baseDirectory);
      })
      .def(
          "montecarlo",
          [](const std::shared_ptr<Hierarchy>& h, int runs, std::uint64_t seed, int jobs, const std::string& dir) {
            campaign::CampaignSpec spec;
            spec.runs = runs;
            spec.seed = seed;
            spec.jobs = jobs;
            const nlohmann::json identity = campaign::campaignIdentity(h->config, spec, h->names, h->setup.simulation.steps);
            nlohmann::json report;
            {
              py::gil_scoped_release release;
              report = campaign::runCampaign(h->setup, identity, spec, dir, nullptr).report;
            }
            return toPython(report);
          },
          py::arg("runs"), py::arg("seed"), py::arg("jobs"), py::arg("directory"));

  m.def(
      "register_model",
      [](const std::string& name, py::function f, Eigen::Index nx, Eigen::Index nu, py::object jacobian, double Ts,
         std::optional<MatrixXd> A, std::optional<MatrixXd> B) {
        if (nx < 1 || nu < 1) throw py::value_error("register_model: nx and nu must be >= 1");
        if (!(Ts > 0)) throw py::value_error("register_model: sampling_time must be > 0");
        std::optional<model::LinearStructure> structure;
        if (A || B) {
          if (!A || !B) throw py::value_error("register_model: give both A and B of the structure x+ = A x + g(x) + B u");
          if (A->rows() != nx || A->cols() != nx || B->rows() != nx || B->cols() != nu)
            throw ShapeError("register_model: A must be " + std::to_string(nx) + " x " + std::to_string(nx) + " and B " +
                             std::to_string(nx) + " x " + std::to_string(nu) + ", got " + std::to_string(A->rows()) + " x " +
                             std::to_string(A->cols()) + " and " + std::to_string(B->rows()) + " x " + std::to_string(B->cols()));
          structure = model::LinearStructure{*A, *B, false};
        }
        auto model = std::make_shared<PyModel>(name, std::move(f), std::move(jacobian), nx, nu, Ts, std::move(structure));
        plugin::registerInProcess<model::Model>(name, [model, name](const nlohmann::json& o) -> std::shared_ptr<model::Model> {
          if (!o.is_null() && !(o.is_object() && o.empty()))
            throw ConfigError("", "the Python model '" + name + "' takes no options");
          return model;
        });
      },
      py::arg("name"), py::arg("f"), py::arg("nx"), py::arg("nu"), py::arg("jacobian") = py::none(), py::arg("sampling_time") = 1.0,
      py::arg("A") = py::none(), py::arg("B") = py::none(),
      "makes f(x, u) -> x+ (and jacobian(x, u) -> (Fx, Fu), else finite differences) the model plugin `name` of this process; "
      "A and B: its structure x+ = A x + g(x) + B u (compensation, model-error tubes)");
  m.def("_model_plugins", [] {
    std::vector<std::pair<std::string, std::string>> out;  // (name, library) of the model plugins on the search path
    for (const auto& d : plugin::Registry().list())
      if (d.family == plugin::Family::Model) out.emplace_back(d.name, d.path);
    return out;
  });
  m.def("unregister_model", [](const std::string& name) { return plugin::unregisterInProcess(plugin::Family::Model, name); });

  py::class_<PyModelHandle>(m, "Model", "A model plugin evaluated from Python.")
      .def_property_readonly("name", [](const PyModelHandle& h) { return h.m->name(); })
      .def_property_readonly("nx", [](const PyModelHandle& h) { return h.m->nx(); })
      .def_property_readonly("nu", [](const PyModelHandle& h) { return h.m->nu(); })
      .def_property_readonly("sampling_time", [](const PyModelHandle& h) { return h.m->samplingTime(); })
      .def_property_readonly("jacobian_kind", [](const PyModelHandle& h) { return std::string(model::toString(h.m->jacobianKind())); })
      .def(
          "step",
          [](const PyModelHandle& h, const VectorXd& x, const VectorXd& u) {
            if (x.size() != h.m->nx() || u.size() != h.m->nu())
              throw ShapeError(h.m->name() + ": step takes x of " + std::to_string(h.m->nx()) + " and u of " + std::to_string(h.m->nu()) +
                               " entries, got " + std::to_string(x.size()) + " and " + std::to_string(u.size()));
            py::gil_scoped_release release;
            return h.m->step(x, u);
          },
          py::arg("x"), py::arg("u"), "f(x, u)")
      .def(
          "linearize",
          [](const PyModelHandle& h, const VectorXd& x, const VectorXd& u) {
            if (x.size() != h.m->nx() || u.size() != h.m->nu())
              throw ShapeError(h.m->name() + ": linearize takes x of " + std::to_string(h.m->nx()) + " and u of " +
                               std::to_string(h.m->nu()) + " entries");
            py::gil_scoped_release release;
            return h.m->linearize(x, u);
          },
          py::arg("x"), py::arg("u"), "(df/dx, df/du) at (x, u)");
  m.def(
      "model",
      [](const std::string& name, py::object options) {
        PyModelHandle h;
        h.registry = std::make_shared<plugin::Registry>();
        h.m = h.registry->create<model::Model>(name, options.is_none() ? nlohmann::json::object() : fromPython(options), "/options");
        return h;
      },
      py::arg("name"), py::arg("options") = py::none(), "a model plugin (or a registered Python model) with its options");

  m.def(
      "_load",
      [](py::object cfg, const std::string& base, const std::vector<std::string>& only, bool allowFilePluginPaths) {
        return load(fromPython(cfg), base, only, allowFilePluginPaths);
      },
      py::arg("config"), py::arg("base"), py::arg("only"), py::arg("allow_file_plugin_paths") = false);
  m.def(
      "_design",
      [](py::object system, const std::string& base, const std::string& start, double budgetMs, int maxLevels) {
        autodesign::Request r;
        r.system = fromPython(system);
        r.baseDirectory = base;
        r.start = start;
        r.budgetMs = budgetMs;
        r.maxLevels = maxLevels;
        autodesign::Outcome o;
        {
          py::gil_scoped_release release;
          o = autodesign::designHierarchy(r);
        }
        return toPython(autodesign::toJson(o));
      },
      py::arg("system"), py::arg("base"), py::arg("start"), py::arg("budget_ms"), py::arg("max_levels"));
  m.def("_read_file", [](const std::string& path) { return toPython(json::readFile(path)); });
  m.def("_write_file", [](const std::string& path, const std::string& text) { io::writeFileAtomic(path, text); });
  m.def("_ensure_directory", [](const std::string& dir) { io::ensureOutputDirectory(dir); });
}
