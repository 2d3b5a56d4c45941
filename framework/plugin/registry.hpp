#pragma once
// Finds plugins by family and name, checks their ABI, validates options against their schema,
// and creates objects whose lifetime keeps the library loaded.
#include <boost/dll/shared_library.hpp>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "plugin/plugin_api.hpp"
#include "util/error.hpp"

namespace pcmpc::plugin {

class PluginError : public Error {
 public:
  using Error::Error;
};

/// No library on the search path provides the plugin (the message lists every path tried), or the
/// first file of its name there is no loadable plugin of that family and name.
class PluginNotFound : public PluginError {
 public:
  using PluginError::PluginError;
};

/// The plugin's file was found outside the installed folders while the registry loads only
/// installed plugins (Registry::loadOnlyInstalled, `pcmpc validate --no-sets`): it was not
/// loaded, nothing of it ran. The message names the file and where its folder comes from.
class PluginNotLoaded : public PluginError {
 public:
  using PluginError::PluginError;
};

/// A plugin library a registry loaded: what a run's summary.json records under "plugins".
struct LoadedPlugin {
  Family family;
  std::string name, version;
  std::string path;    ///< the library file
  std::string sha256;  ///< of the file's contents when it was loaded (64 hex digits)
};

struct PluginDescription {
  std::string path, name, version, description;
  Family family;
  nlohmann::json optionsSchema;
};

/// A plugin the process provides itself instead of a library (a model written in Python:
/// pcmpc.register_model): found by family and name before the search path. It takes the options
/// object as given (no schema).
using InProcessFactory = std::function<std::shared_ptr<void>(const nlohmann::json& options)>;
void registerInProcessFactory(Family f, const std::string& name, InProcessFactory factory);
/// Registers (or replaces) the in-process plugin `name` of `Interface`'s family.
template <class Interface>
void registerInProcess(const std::string& name, std::function<std::shared_ptr<Interface>(const nlohmann::json&)> create) {
  registerInProcessFactory(Interface::kPluginFamily, name,
                           [create = std::move(create)](const nlohmann::json& o) { return std::shared_ptr<void>(create(o)); });
}
/// Removes an in-process plugin; false when there was none.
bool unregisterInProcess(Family f, const std::string& name);
/// The in-process plugin's factory, empty when there is none.
InProcessFactory inProcessFactory(Family f, const std::string& name);

/// An option's type with its bounds or choices, from its schema entry: "number > 0",
/// "integer in [0, 20]", "one of `a`, `b`", "array", "object {`lower`, `upper`}".
std::string optionTypeText(const nlohmann::json& option);

/// The option tables of docs/plugin-options.md (`pcmpc plugins --markdown`): per plugin, every
/// option's key, type and bounds, default and description, from its declaration (plugin/options.hpp).
std::string optionsMarkdown(const std::vector<PluginDescription>& plugins);

class Registry {
 public:
  /// Where a folder of the search path comes from.
  enum class Origin {
    PluginPaths,  ///< a hierarchy file's plugin_paths (searched only when the user allows them)
    Environment,  ///< $PCMPC_PLUGIN_PATH
    Installed,    ///< the build tree's or the install prefix's plugin folder (pcmpc's own)
  };

  /// Search path, in order: filePaths (a hierarchy file's plugin_paths, when the user allowed
  /// them: config::LoadOptions), $PCMPC_PLUGIN_PATH (colon-separated), the build tree's plugin
  /// folder, the install prefix's lib/pcmpc/plugins. A folder that is one of the last two is an
  /// installed one wherever it is listed.
  explicit Registry(std::vector<std::string> filePaths = {});

  const std::vector<std::string>& searchPath() const { return path_; }
  /// Where the i-th folder of searchPath() comes from.
  Origin origin(size_t i) const { return origin_.at(i); }

  /// From now on only libraries in installed folders are loaded: a plugin whose file is found
  /// first in another folder throws PluginNotLoaded, and nothing of that file runs (`pcmpc
  /// validate --no-sets`: a check that executes no code from a folder the user did not install).
  void loadOnlyInstalled(bool on) { installedOnly_ = on; }
  /// The folders of a hierarchy file's plugin_paths that are not searched (not allowed): a
  /// plugin that is not found names them, and says which of them holds a file of its name.
  void setIgnoredPaths(std::vector<std::string> paths) { ignored_ = std::move(paths); }

  /// The warnings about the plugins found so far, once each: a plugin found in a folder that is
  /// not an installed one which shadows an installed plugin of the same file name (both paths).
  /// Each is also logged (spdlog::warn) when it arises, unless logWarnings(false).
  const std::vector<std::string>& warnings() const { return warnings_; }
  void logWarnings(bool on) { logWarnings_ = on; }

  /// The plugin libraries this registry loaded, in the order it loaded them.
  std::vector<LoadedPlugin> loaded() const;

  /// Creates an object of `Interface` (which must name its family as `kPluginFamily`).
  /// `pointer` is the JSON pointer of the options, used in error messages.
  template <class Interface>
  std::shared_ptr<Interface> create(const std::string& name, const nlohmann::json& options,
                                    const std::string& pointer = "") const {
    if (const InProcessFactory own = inProcessFactory(Interface::kPluginFamily, name)) {
      std::shared_ptr<Interface> obj;
      try {
        obj = std::static_pointer_cast<Interface>(own(options));  // registered as Interface
      } catch (const ConfigError& e) {
        throw e.under(pointer);
      }
      if (!obj) throw PluginError(std::string(toString(Interface::kPluginFamily)) + " plugin '" + name + "' (in-process): its factory returned null");
      return obj;
    }
    Interface* obj = nullptr;
    std::shared_ptr<void> lib = createWith(Interface::kPluginFamily, name, options, pointer,
                                           [&obj](const boost::dll::shared_library& l, const nlohmann::json& filled) {
                                             obj = l.get_alias<CreateFn<Interface>>("pcmpc_plugin_create")(filled);
                                             return obj != nullptr;
                                           });
    return std::shared_ptr<Interface>(obj, [lib = std::move(lib)](Interface* p) mutable {
      delete p;     // runs the plugin's destructor ...
      lib.reset();  // ... before the library may be unloaded
    });
  }

  /// Every plugin found on the search path (libraries that fail to load are reported in `problems`).
  std::vector<PluginDescription> list(std::vector<std::string>* problems = nullptr) const;

  static std::string fileName(Family f, const std::string& name);

 private:
  /// Finds and loads the plugin, validates and default-fills its options, and calls `invoke` (the
  /// family's typed creator; false: it returned null), turning what it throws into pcmpc errors
  /// that name the options' pointer. Returns the library, which must outlive the object.
  using Invoke = std::function<bool(const boost::dll::shared_library&, const nlohmann::json& filled)>;
  std::shared_ptr<void> createWith(Family f, const std::string& name, const nlohmann::json& options, const std::string& pointer,
                                   const Invoke& invoke) const;
  /// Records (and logs) the warning once.
  void warn(const std::string& text) const;
  /// The warning (about `what`) when the file `candidate`, found in folder `i` that is not an
  /// installed one, shadows a file of the same name in an installed folder; nothing is loaded.
  void checkShadowing(const std::string& what, size_t i, const std::string& candidate) const;

  std::vector<std::string> path_;
  std::vector<Origin> origin_;  ///< per folder of path_
  std::vector<std::string> ignored_;
  bool installedOnly_ = false, logWarnings_ = true;
  mutable std::vector<std::string> warnings_;
  struct Library {
    std::shared_ptr<void> lib;
    LoadedPlugin record;
  };
  // Libraries stay loaded at least as long as the registry: values a plugin creates besides the
  // object itself (e.g. a shared_ptr made inside the plugin) may refer to its code.
  mutable std::vector<Library> loaded_;
};

}  // namespace pcmpc::plugin
