#pragma once
// What a plugin library exports. A plugin is a shared library named
//   pcmpc-<family>-<name>.so
// exporting (through BOOST_DLL_ALIAS) two symbols:
//   pcmpc_plugin_info     : const PluginInfo* ()           -- name, family, version, ABI, schema
//   pcmpc_plugin_create   : void* (const nlohmann::json&)  -- a new object of the family's interface
// Use PCMPC_PLUGIN(...) below rather than writing them by hand.
#include <boost/dll/alias.hpp>
#include <memory>
#include <nlohmann/json.hpp>

#include "plugin/family.hpp"

namespace pcmpc::plugin {

/// Bumped whenever an interface class or PluginInfo changes layout.
inline constexpr int kAbiVersion = 5;

struct PluginInfo {
  int abiVersion;
  Family family;
  const char* name;
  const char* version;
  const char* description;
  const char* optionsSchema;  ///< JSON Schema (subset) of the options object
};

using InfoFn = const PluginInfo*();
using CreateFn = void*(const nlohmann::json&);

}  // namespace pcmpc::plugin

/// Defines and exports a plugin. CREATE is a function `std::unique_ptr<Interface>(const json&)`
/// where Interface is the family's interface (model::Model, solver::QpSolver, solver::NlpSolver,
/// tube::TubeDesigner); options have been validated against SCHEMA and defaults filled in.
#define PCMPC_PLUGIN(FAMILY, NAME, VERSION, DESCRIPTION, SCHEMA, CREATE)                              \
  namespace {                                                                                         \
  const ::pcmpc::plugin::PluginInfo* pcmpcPluginInfo() {                                              \
    static const ::pcmpc::plugin::PluginInfo info{::pcmpc::plugin::kAbiVersion, FAMILY, NAME, VERSION, \
                                                  DESCRIPTION, SCHEMA};                               \
    return &info;                                                                                     \
  }                                                                                                   \
  void* pcmpcPluginCreate(const nlohmann::json& options) { return CREATE(options).release(); }       \
  }                                                                                                   \
  BOOST_DLL_ALIAS(pcmpcPluginInfo, pcmpc_plugin_info)                                                 \
  BOOST_DLL_ALIAS(pcmpcPluginCreate, pcmpc_plugin_create)
