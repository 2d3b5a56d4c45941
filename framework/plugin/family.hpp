#pragma once
namespace pcmpc::plugin {
/// Plugin families; each interface class names its family as `kPluginFamily`.
enum class Family { Model, QpSolver, NlpSolver, TubeDesigner };
const char* toString(Family f);
}  // namespace pcmpc::plugin
