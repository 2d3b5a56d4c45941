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

/// No library on the search path provides the plugin (the message lists every path tried).
class PluginNotFound : public PluginError {
 public:
  using PluginError::PluginError;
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
  /// Search path, in order: extraPaths (the config's plugin_paths), $PCMPC_PLUGIN_PATH
  /// (colon-separated), the build tree's plugin folder, the install prefix's lib/pcmpc/plugins.
  explicit Registry(std::vector<std::string> extraPaths = {});

  const std::vector<std::string>& searchPath() const { return path_; }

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
  std::vector<std::string> path_;
  // Libraries stay loaded at least as long as the registry: values a plugin creates besides the
  // object itself (e.g. a shared_ptr made inside the plugin) may refer to its code.
  mutable std::vector<std::pair<std::string, std::shared_ptr<void>>> loaded_;
};

}  // namespace pcmpc::plugin
