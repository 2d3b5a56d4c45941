#include "plugin/registry.hpp"

#include <spdlog/spdlog.h>

#include <boost/dll/runtime_symbol_info.hpp>
#include <boost/core/demangle.hpp>
#include <boost/dll/shared_library.hpp>
#include <algorithm>
#include <cmath>
#include <boost/filesystem.hpp>
#include <cstdlib>
#include <map>
#include <mutex>
#include <sstream>

#include "json/json.hpp"
#include "util/sha256.hpp"

#ifndef PCMPC_BUILD_PLUGIN_DIR
#define PCMPC_BUILD_PLUGIN_DIR ""
#endif
#ifndef PCMPC_INSTALL_PLUGIN_DIR
#define PCMPC_INSTALL_PLUGIN_DIR ""
#endif
#ifndef PCMPC_BUILD_LIB_DIR
#define PCMPC_BUILD_LIB_DIR ""
#endif

namespace pcmpc::plugin {

namespace fs = boost::filesystem;

namespace {
std::mutex& inProcessMutex() {
  static std::mutex m;
  return m;
}
std::map<std::pair<Family, std::string>, InProcessFactory>& inProcessTable() {
  static std::map<std::pair<Family, std::string>, InProcessFactory> t;
  return t;
}
}  // namespace


const char* toString(Family f) {
  switch (f) {
    case Family::Model: return "model";
    case Family::QpSolver: return "qp_solver";
    case Family::NlpSolver: return "nlp_solver";
    case Family::TubeDesigner: return "tube_designer";
  }
  return "?";
}

namespace {
const char* filePrefix(Family f) {
  switch (f) {
    case Family::Model: return "model";
    case Family::QpSolver: return "qp";
    case Family::NlpSolver: return "nlp";
    case Family::TubeDesigner: return "tube";
  }
  return "?";
}
}  // namespace

std::string Registry::fileName(Family f, const std::string& name) {
  return std::string("pcmpc-") + filePrefix(f) + "-" + name + ".so";
}

Registry::Registry(std::vector<std::string> filePaths) : path_(std::move(filePaths)), origin_(path_.size(), Origin::PluginPaths) {
  if (const char* env = std::getenv("PCMPC_PLUGIN_PATH")) {
    std::stringstream ss(env);
    std::string item;
    while (std::getline(ss, item, ':'))
      if (!item.empty()) path_.push_back(item), origin_.push_back(Origin::Environment);
  }
  // The build tree's plugin folder when this library is the one in the build tree; otherwise the
  // plugin folder of the prefix this library is installed in (<prefix>/lib/pcmpc/plugins). Where
  // this library lies does not change while it is loaded: found once per process.
  static const std::string own = [] {
    boost::system::error_code ec;
    const fs::path self = fs::weakly_canonical(boost::dll::this_line_location(ec).parent_path(), ec);
    if (!ec && fs::equivalent(self, fs::path(PCMPC_BUILD_LIB_DIR), ec) && std::string(PCMPC_BUILD_PLUGIN_DIR).size())
      return std::string(PCMPC_BUILD_PLUGIN_DIR);
    return self.empty() ? std::string() : (self / "pcmpc" / "plugins").string();
  }();
  std::vector<std::string> installed;
  if (!own.empty()) installed.push_back(own);
  if (std::string(PCMPC_INSTALL_PLUGIN_DIR).size() && std::find(installed.begin(), installed.end(), PCMPC_INSTALL_PLUGIN_DIR) == installed.end())
    installed.emplace_back(PCMPC_INSTALL_PLUGIN_DIR);
  // a folder named by the file or the environment that is an installed one counts as installed
  for (size_t i = 0; i < path_.size(); ++i)
    for (const auto& dir : installed) {
      boost::system::error_code ec;
      if (path_[i] == dir || fs::equivalent(fs::path(path_[i]), fs::path(dir), ec)) origin_[i] = Origin::Installed;
    }
  for (const auto& dir : installed)
    if (std::find(path_.begin(), path_.end(), dir) == path_.end()) path_.push_back(dir), origin_.push_back(Origin::Installed);
}

namespace {
const char* originText(Registry::Origin o) {
  switch (o) {
    case Registry::Origin::PluginPaths: return "a folder of the hierarchy file's plugin_paths";
    case Registry::Origin::Environment: return "a folder of $PCMPC_PLUGIN_PATH";
    case Registry::Origin::Installed: return "an installed plugin folder";
  }
  return "?";
}
}  // namespace

void Registry::warn(const std::string& text) const {
  if (std::find(warnings_.begin(), warnings_.end(), text) != warnings_.end()) return;
  warnings_.push_back(text);
  if (logWarnings_) spdlog::warn("{}", text);
}

void Registry::checkShadowing(const std::string& what, size_t i, const std::string& candidateFile) const {
  if (origin_[i] == Origin::Installed) return;
  const fs::path candidate(candidateFile);
  for (size_t j = i + 1; j < path_.size(); ++j) {
    if (origin_[j] != Origin::Installed) continue;
    const fs::path other = fs::path(path_[j]) / candidate.filename();
    boost::system::error_code ec;
    if (!fs::exists(other, ec) || fs::equivalent(candidate, other, ec)) continue;
    warn(what + ": " + candidate.string() + " (" + originText(origin_[i]) + ") shadows the installed " + other.string());
    return;
  }
}

std::vector<LoadedPlugin> Registry::loaded() const {
  std::vector<LoadedPlugin> out;
  for (const auto& l : loaded_) out.push_back(l.record);
  return out;
}

namespace {
struct Loaded {
  std::shared_ptr<boost::dll::shared_library> lib;
  const PluginInfo* info = nullptr;
};

// Boost.DLL's "shared_library::load() failed (dlerror system message: M): <errno text>" as M, with
// an undefined symbol's name demangled (a plugin linked without a library it needs)
std::string loadErrorText(const std::string& what) {
  const std::string open = "dlerror system message: ";
  std::string m = what;
  const size_t a = what.find(open), b = what.rfind("): ");
  if (a != std::string::npos && b != std::string::npos && b > a) m = what.substr(a + open.size(), b - a - open.size());
  const std::string undef = "undefined symbol: ";
  const size_t u = m.find(undef);
  if (u != std::string::npos) {
    const size_t s0 = u + undef.size(), s1 = m.find_first_of(" \t,)", s0);
    const std::string sym = m.substr(s0, s1 == std::string::npos ? std::string::npos : s1 - s0);
    const std::string readable = boost::core::demangle(sym.c_str());
    if (readable != sym) m += " (" + readable + "; link the plugin with the library that defines it)";
    else m += " (link the plugin with the library that defines it)";
  }
  return m;
}

// Loads one library and checks its exports; throws PluginError with the reason.
Loaded loadLibrary(const fs::path& file) {
  Loaded l;
  try {
    l.lib = std::make_shared<boost::dll::shared_library>(file, boost::dll::load_mode::rtld_now | boost::dll::load_mode::rtld_local);
  } catch (const std::exception& e) {
    throw PluginError("cannot load: " + loadErrorText(e.what()));
  }
  if (!l.lib->has("pcmpc_plugin_info"))
    throw PluginError("not a pcmpc plugin: symbol 'pcmpc_plugin_info' is missing (export it with PCMPC_PLUGIN)");
  if (!l.lib->has("pcmpc_plugin_create"))
    throw PluginError("factory symbol 'pcmpc_plugin_create' is missing (export it with PCMPC_PLUGIN)");
  l.info = l.lib->get_alias<InfoFn>("pcmpc_plugin_info")();
  if (!l.info) throw PluginError("pcmpc_plugin_info returned null");
  if (l.info->abiVersion != kAbiVersion)
    throw PluginError("plugin ABI version " + std::to_string(l.info->abiVersion) + " does not match pcmpc's ABI version " +
                      std::to_string(kAbiVersion) + "; rebuild the plugin against this pcmpc");
  return l;
}

// A plugin's options schema, parsed once per process (a registry is made for every file loaded;
// the text is the key: libraries at the same path may differ between loads).
const nlohmann::json& optionsSchema(const char* text) {
  static std::mutex m;
  static std::map<std::string, nlohmann::json> parsed;  // never erased: references stay valid
  const std::string key = text ? text : "{}";
  const std::lock_guard<std::mutex> lock(m);
  auto it = parsed.find(key);
  if (it == parsed.end()) it = parsed.emplace(key, nlohmann::json::parse(key)).first;
  return it->second;
}
}  // namespace

std::shared_ptr<void> Registry::createWith(Family f, const std::string& name, const nlohmann::json& options,
                                           const std::string& pointer, const Invoke& invoke) const {
  const std::string file = fileName(f, name);
  const std::string who = std::string(toString(f)) + " plugin '" + name + "'";
  std::vector<std::string> tried;
  // The first file of the plugin's name on the search path is the plugin: one that cannot be used
  // is an error (the folders after it are not searched), so the order the user chose is the order
  // that counts and no other library of that name is taken in its place.
  auto unusable = [&](const std::string& why) {
    std::ostringstream os;
    os << who << " not found (the first file of its name on the search path cannot be used; the folders after it are not searched); searched:";
    for (const auto& t : tried) os << "\n  " << t;
    return PluginNotFound(os.str() + ": " + why);
  };
  for (size_t i = 0; i < path_.size(); ++i) {
    const fs::path candidate = fs::path(path_[i]) / file;
    Loaded l;
    const auto known = std::find_if(loaded_.begin(), loaded_.end(), [&](const Library& e) { return e.record.path == candidate.string(); });
    std::string sha256;
    if (known != loaded_.end()) {  // this registry loaded it before (another level): no look-up, no dlopen
      l.lib = std::static_pointer_cast<boost::dll::shared_library>(known->lib);
      l.info = l.lib->get_alias<InfoFn>("pcmpc_plugin_info")();
    } else {
      boost::system::error_code ec;  // the non-throwing query: a name too long for a path is "not found"
      if (!fs::exists(candidate, ec)) {
        const bool odd = ec && ec != boost::system::errc::no_such_file_or_directory;
        tried.push_back(candidate.string() + (odd ? ": " + ec.message() : std::string(": not found")));
        continue;
      }
      checkShadowing(who, i, candidate.string());  // said before anything of the file runs
      if (installedOnly_ && origin_[i] != Origin::Installed)
        throw PluginNotLoaded(who + " is " + candidate.string() + ", in " + originText(origin_[i]) +
                              ": not loaded (only the installed plugins are loaded here; nothing of this file ran)");
      tried.push_back(candidate.string());
      try {
        sha256 = sha256File(candidate.string());  // the bytes about to be loaded
        l = loadLibrary(candidate);
      } catch (const Error& e) {
        throw unusable(e.what());
      }
    }
    if (l.info->family != f || name != l.info->name) {
      if (tried.empty() || tried.back() != candidate.string()) tried.push_back(candidate.string());
      throw unusable(std::string("declares ") + toString(l.info->family) + " plugin '" + l.info->name + "'");
    }
    const nlohmann::json& schema = optionsSchema(l.info->optionsSchema);
    const nlohmann::json opts = options.is_null() ? nlohmann::json::object() : options;
    json::validate(opts, schema, pointer);  // ConfigError names the bad key
    const nlohmann::json filled = json::applyDefaults(opts, schema);
    bool created = false;
    // What the factory throws is copied into an exception made here, while the library is still
    // loaded: the original's vtable lives in the plugin, which is unloaded once the last owner of
    // the library goes away during unwinding (reading its what() then would crash). Pointers in a
    // plugin's ConfigError are relative to its options ("/A") and become full ones here.
    try {
      created = invoke(*l.lib, filled);
    } catch (const pcmpc::ConfigError& e) {
      throw e.under(pointer);
    } catch (const Error& e) {
      throw pcmpc::ConfigError(pointer, e.what());
    } catch (const std::exception& e) {
      throw PluginError(who + " failed to create its object from the options at " + (pointer.empty() ? "/" : pointer) + ": " + e.what());
    } catch (...) {
      throw PluginError(who + " threw an unknown exception while creating its object from the options at " +
                        (pointer.empty() ? "/" : pointer));
    }
    if (known == loaded_.end())
      loaded_.push_back({std::static_pointer_cast<void>(l.lib), {f, l.info->name, l.info->version, candidate.string(), sha256}});
    if (!created) throw PluginError(who + ": factory returned null");
    return std::static_pointer_cast<void>(l.lib);
  }
  std::ostringstream os;
  os << who << " not found; searched:";
  for (const auto& t : tried) os << "\n  " << t;
  if (tried.empty()) os << " (empty search path: set PCMPC_PLUGIN_PATH or plugin_paths)";
  if (!ignored_.empty()) {  // what the file's plugin_paths would have offered (nothing is loaded to say so)
    os << "\n  not searched, the hierarchy file's plugin_paths (allow them with --allow-file-plugin-paths or "
          "PCMPC_ALLOW_FILE_PLUGIN_PATHS=1 if you trust the file):";
    for (const auto& dir : ignored_) {
      boost::system::error_code ec;
      os << " " << dir << (fs::exists(fs::path(dir) / file, ec) ? " (holds " + file + ")" : "");
    }
  }
  std::string own;  // in-process plugins of the family (pcmpc.register_model)
  {
    const std::lock_guard<std::mutex> lock(inProcessMutex());
    for (const auto& [key, factory] : inProcessTable())
      if (key.first == f) own += (own.empty() ? "" : ", ") + key.second, (void)factory;
  }
  if (!own.empty()) os << "\n  registered in this process: " << own;
  // what the search path has instead, by file name (nothing is loaded): the family's plugins, and
  // the same name in another family (e.g. an nlp_solver named where a qp_solver belongs)
  std::vector<std::string> available;
  std::string elsewhere;
  const std::string prefix = std::string("pcmpc-") + filePrefix(f) + "-";
  for (const auto& dir : path_) {
    boost::system::error_code ec;
    if (!fs::is_directory(dir, ec)) continue;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string fn = it->path().filename().string();
      if (fn.size() > prefix.size() + 3 && fn.compare(0, prefix.size(), prefix) == 0 && fn.compare(fn.size() - 3, 3, ".so") == 0) {
        const std::string other = fn.substr(prefix.size(), fn.size() - prefix.size() - 3);
        if (std::find(available.begin(), available.end(), other) == available.end()) available.push_back(other);
      }
      for (const Family g : {Family::Model, Family::QpSolver, Family::NlpSolver, Family::TubeDesigner})
        if (g != f && elsewhere.empty() && fn == fileName(g, name)) elsewhere = toString(g);
    }
  }
  if (!elsewhere.empty())
    os << "\n  '" << name << "' is a plugin of family " << elsewhere << ", not " << toString(f);
  if (!available.empty()) {
    std::sort(available.begin(), available.end());
    os << "\n  " << toString(f) << " plugins on the search path, by file name (`pcmpc plugins` loads and checks them):";
    for (const auto& a : available) os << " " << a;
  }
  throw PluginNotFound(os.str());
}

std::vector<PluginDescription> Registry::list(std::vector<std::string>* problems) const {
  std::vector<PluginDescription> out;
  std::vector<std::string> seen;
  for (size_t i = 0; i < path_.size(); ++i) {
    const std::string& dir = path_[i];
    boost::system::error_code ec;
    if (!fs::is_directory(dir, ec)) continue;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string fn = e.path().filename().string();
      if (fn.rfind("pcmpc-", 0) == 0 && e.path().extension() == ".so") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    for (const auto& file : files) {
      if (std::find(seen.begin(), seen.end(), file.filename().string()) != seen.end()) continue;  // shadowed
      if (installedOnly_ && origin_[i] != Origin::Installed) {
        if (problems) problems->push_back(file.string() + ": not loaded (" + originText(origin_[i]) + "; only the installed plugins are loaded here)");
        continue;
      }
      checkShadowing(file.filename().string(), i, file.string());
      try {
        const Loaded l = loadLibrary(file);
        seen.push_back(file.filename().string());
        out.push_back({file.string(), l.info->name, l.info->version, l.info->description, l.info->family,
                       nlohmann::json::parse(l.info->optionsSchema ? l.info->optionsSchema : "{}")});
      } catch (const std::exception& e) {
        if (problems) problems->push_back(file.string() + ": " + e.what());
      }
    }
  }
  return out;
}

void registerInProcessFactory(Family f, const std::string& name, InProcessFactory factory) {
  const std::lock_guard<std::mutex> lock(inProcessMutex());
  inProcessTable()[{f, name}] = std::move(factory);
}

bool unregisterInProcess(Family f, const std::string& name) {
  const std::lock_guard<std::mutex> lock(inProcessMutex());
  return inProcessTable().erase({f, name}) > 0;
}

InProcessFactory inProcessFactory(Family f, const std::string& name) {
  const std::lock_guard<std::mutex> lock(inProcessMutex());
  const auto it = inProcessTable().find({f, name});
  return it == inProcessTable().end() ? InProcessFactory() : it->second;
}

std::string optionTypeText(const nlohmann::json& o) {
  auto num = [](const nlohmann::json& v) {  // 0.0 as "0"
    const double x = v.get<double>();
    return x == std::floor(x) && std::abs(x) < 1e15 ? std::to_string(static_cast<long long>(x)) : v.dump();
  };
  if (o.contains("enum")) {
    std::string t = "one of ";
    for (size_t i = 0; i < o["enum"].size(); ++i) t += (i ? ", `" : "`") + o["enum"][i].get<std::string>() + "`";
    return t;
  }
  std::string t = o.value("type", std::string("any"));
  if (o.contains("minimum") && o.contains("maximum")) return t + " in [" + num(o["minimum"]) + ", " + num(o["maximum"]) + "]";
  if (o.contains("exclusiveMinimum")) t += " > " + num(o["exclusiveMinimum"]);
  if (o.contains("minimum")) t += " >= " + num(o["minimum"]);
  if (o.contains("maximum")) t += " <= " + num(o["maximum"]);
  if (t == "object" && o.contains("properties")) {
    std::string keys;
    for (auto it = o["properties"].begin(); it != o["properties"].end(); ++it) keys += (keys.empty() ? "" : ", ") + std::string("`") + it.key() + "`";
    t += " {" + keys + "}";
  }
  return t;
}

namespace {
std::string cell(std::string s) {  // a Markdown table cell: '|' escaped
  std::string out;
  for (char c : s) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out;
}
}  // namespace

std::string optionsMarkdown(const std::vector<PluginDescription>& plugins) {
  std::ostringstream os;
  os << "# Plugin options\n\n"
        "Every option of every plugin that comes with pcmpc: its type and bounds, its default and what it does. The\n"
        "tables are generated from each plugin's option declaration (`plugin::OptionList`, the one place the options are\n"
        "written) by `pcmpc plugins --markdown > docs/plugin-options.md`; a test fails when this file and the plugins\n"
        "disagree. Options go in the `\"options\"` object next to the plugin's name (docs/json-reference.md).\n";
  for (const auto& d : plugins) {
    os << "\n## " << toString(d.family) << " `" << d.name << "` (" << d.version << ")\n\n" << d.description << "\n\n";
    const nlohmann::json props = d.optionsSchema.value("properties", nlohmann::json::object());
    if (props.empty()) {
      os << "No options.\n";
      continue;
    }
    const nlohmann::json required = d.optionsSchema.value("required", nlohmann::json::array());
    os << "| option | type | default | description |\n|---|---|---|---|\n";
    for (auto it = props.begin(); it != props.end(); ++it) {
      const nlohmann::json& o = it.value();
      const bool req = std::find(required.begin(), required.end(), it.key()) != required.end();
      const std::string def = o.contains("default") ? "`" + o["default"].dump() + "`" : (req ? "required" : "none");
      os << "| `" << it.key() << "` | " << cell(optionTypeText(o)) << " | " << def << " | " << cell(o.value("description", "")) << " |\n";
    }
  }
  return os.str();
}

}  // namespace pcmpc::plugin
