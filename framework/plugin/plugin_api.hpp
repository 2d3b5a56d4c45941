#pragma once
// What a plugin library exports. A plugin is a shared library named
//   pcmpc-<family>-<name>.so
// exporting (through BOOST_DLL_ALIAS) two symbols:
//   pcmpc_plugin_info     : const PluginInfo* ()           -- name, family, version, ABI, schema
//   pcmpc_plugin_create   : Interface* (const nlohmann::json&)  -- a new object of the family's
//                           interface (CreateFn<Interface>: model::Model, solver::QpSolver, ...)
// Register a plugin with one line, by family (the options declared once, plugin/options.hpp):
//   PCMPC_QP_SOLVER_PLUGIN(Class, "name", "1.0.0", "what it does", kOptions)
//   PCMPC_NLP_SOLVER_PLUGIN(Class, ...)   PCMPC_TUBE_DESIGNER_PLUGIN(Class, ...)
//   PCMPC_MODEL_PLUGIN("name", "1.0.0", "what it is", kOptions, factory)
// where Class derives from the family's interface and is constructed from the typed options, and a
// model's factory is `std::unique_ptr<pcmpc::model::Model>(const Options&)`. PCMPC_PLUGIN is the
// low-level form they expand to.
#include <boost/dll/alias.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <type_traits>

#include "plugin/family.hpp"

namespace pcmpc::plugin {

/// Bumped whenever an interface class or PluginInfo changes layout.
inline constexpr int kAbiVersion = 11;

struct PluginInfo {
  int abiVersion;
  Family family;
  const char* name;
  const char* version;
  const char* description;
  const char* optionsSchema;  ///< JSON Schema (subset) of the options object
};

using InfoFn = const PluginInfo*();
/// The creator a plugin of the family whose interface is `Interface` exports.
template <class Interface>
using CreateFn = Interface*(const nlohmann::json&);

}  // namespace pcmpc::plugin

/// Defines and exports a plugin of the family whose interface is INTERFACE (model::Model,
/// solver::QpSolver, solver::NlpSolver, tube::TubeDesigner: its kPluginFamily). CREATE is a
/// function `std::unique_ptr<INTERFACE>(const json&)`; options have been validated against SCHEMA
/// and defaults filled in.
#define PCMPC_PLUGIN(INTERFACE, NAME, VERSION, DESCRIPTION, SCHEMA, CREATE)                                   \
  namespace {                                                                                                 \
  const ::pcmpc::plugin::PluginInfo* pcmpcPluginInfo() {                                                      \
    static const ::pcmpc::plugin::PluginInfo info{::pcmpc::plugin::kAbiVersion, INTERFACE::kPluginFamily, NAME, \
                                                  VERSION, DESCRIPTION, SCHEMA};                              \
    return &info;                                                                                             \
  }                                                                                                           \
  INTERFACE* pcmpcPluginCreate(const nlohmann::json& options) {                                               \
    static_assert(std::is_same_v<decltype(&pcmpcPluginCreate), ::pcmpc::plugin::CreateFn<INTERFACE>*>);       \
    return std::unique_ptr<INTERFACE>(CREATE(options)).release();                                             \
  }                                                                                                           \
  }                                                                                                           \
  BOOST_DLL_ALIAS(pcmpcPluginInfo, pcmpc_plugin_info)                                                 \
  BOOST_DLL_ALIAS(pcmpcPluginCreate, pcmpc_plugin_create)

// Typed registration (plugin/options.hpp): the schema is the option list's, and the factory gets
// the typed options read from the validated, default-filled options object.
#define PCMPC_PLUGIN_FACTORY_(FAMILY, INTERFACE, NAME, VERSION, DESCRIPTION, OPTIONS, FACTORY)           \
  namespace {                                                                                           \
  std::unique_ptr<INTERFACE> pcmpcCreateTyped(const nlohmann::json& options) {                          \
    return std::unique_ptr<INTERFACE>(FACTORY((OPTIONS).read(options)));                                \
  }                                                                                                     \
  }                                                                                                     \
  PCMPC_PLUGIN(INTERFACE, NAME, VERSION, DESCRIPTION, (OPTIONS).schema(), pcmpcCreateTyped)

#define PCMPC_PLUGIN_CLASS_(FAMILY, INTERFACE, CLASS, NAME, VERSION, DESCRIPTION, OPTIONS)               \
  static_assert(std::is_base_of_v<INTERFACE, CLASS>, #CLASS " must derive from " #INTERFACE);           \
  namespace {                                                                                           \
  template <class O>                                                                                    \
  std::unique_ptr<INTERFACE> pcmpcMakeClass(const O& o) {                                               \
    return std::make_unique<CLASS>(o);                                                                  \
  }                                                                                                     \
  }                                                                                                     \
  PCMPC_PLUGIN_FACTORY_(FAMILY, INTERFACE, NAME, VERSION, DESCRIPTION, OPTIONS, pcmpcMakeClass)

/// A QP solver: CLASS derives from pcmpc::solver::QpSolver and is constructed from the typed options.
#define PCMPC_QP_SOLVER_PLUGIN(CLASS, NAME, VERSION, DESCRIPTION, OPTIONS) \
  PCMPC_PLUGIN_CLASS_(::pcmpc::plugin::Family::QpSolver, ::pcmpc::solver::QpSolver, CLASS, NAME, VERSION, DESCRIPTION, OPTIONS)
/// An NLP solver: CLASS derives from pcmpc::solver::NlpSolver.
#define PCMPC_NLP_SOLVER_PLUGIN(CLASS, NAME, VERSION, DESCRIPTION, OPTIONS) \
  PCMPC_PLUGIN_CLASS_(::pcmpc::plugin::Family::NlpSolver, ::pcmpc::solver::NlpSolver, CLASS, NAME, VERSION, DESCRIPTION, OPTIONS)
/// A tube designer: CLASS derives from pcmpc::tube::TubeDesigner.
#define PCMPC_TUBE_DESIGNER_PLUGIN(CLASS, NAME, VERSION, DESCRIPTION, OPTIONS)                                                  \
  PCMPC_PLUGIN_CLASS_(::pcmpc::plugin::Family::TubeDesigner, ::pcmpc::tube::TubeDesigner, CLASS, NAME, VERSION, DESCRIPTION, \
                      OPTIONS)
/// A model: FACTORY is `std::unique_ptr<pcmpc::model::Model>(const Options&)` (it may choose the
/// class from the options, e.g. the integrator).
#define PCMPC_MODEL_PLUGIN(NAME, VERSION, DESCRIPTION, OPTIONS, FACTORY) \
  PCMPC_PLUGIN_FACTORY_(::pcmpc::plugin::Family::Model, ::pcmpc::model::Model, NAME, VERSION, DESCRIPTION, OPTIONS, FACTORY)
