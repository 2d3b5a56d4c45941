#pragma once
// A box option {"lower": [...], "upper": [...]} as read by plugin::OptionList::box (json-free, so
// that layers without nlohmann::json can take it).
#include <Eigen/Core>

namespace pcmpc::plugin {

struct BoxOption {
  Eigen::VectorXd lower, upper;  ///< sizes checked by the plugin, which knows n
};

}  // namespace pcmpc::plugin
