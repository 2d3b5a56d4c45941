#include "io/report_json.hpp"

#include <string>
#include <variant>
#include <vector>

namespace pcmpc::io {

using nlohmann::json;

namespace {
json vec(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }
}  // namespace

json toJson(const Eigen::MatrixXd& M) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    json r = json::array();
    for (Eigen::Index j = 0; j < M.cols(); ++j) r.push_back(M(i, j));
    rows.push_back(r);
  }
  return rows;
}

json toJson(const tube::Tube& t) {
  json j = json::object();
  for (const auto& [key, value] : t.report.entries) std::visit([&, k = key](const auto& v) { j[k] = v; }, value);
  if (const auto& me = t.report.modelError) {
    j["model_error"] = {{"method", me->child ? "sampled Jacobian deviation |J - [A B]| over X x U, mean-value bound M [|e|; |K e|]"
                                             : "sampled difference between the model below and this level's prediction"},
                        {"bound", "sampled"},
                        {"samples", me->samples},
                        {"seed", me->seed},
                        {"margin", me->margin},
                        {"designs", me->designs},
                        {"half_widths", vec(me->halfWidths)}};
    if (me->jacobianDeviation.size() > 0) j["model_error"]["jacobian_deviation"] = toJson(me->jacobianDeviation);
  }
  j["certificate"] = {{"robustly_invariant", t.certificate.robustlyInvariant},
                      {"facets", t.certificate.facets},
                      {"failing_facets", t.certificate.failingFacets},
                      {"worst_excess", t.certificate.worstExcess},
                      {"seconds", t.certificate.seconds},
                      {"guarantee", tube::toString(t.guarantee.state)}};
  if (!t.guarantee.note.empty()) j["certificate"][t.guarantee.holds() ? "sampled" : "why_not"] = t.guarantee.note;
  if (!t.report.designedFor.empty()) j["designed_for"] = t.report.designedFor;
  if (!t.report.sameAs.empty()) j["same_as"] = t.report.sameAs;
  return j;
}

json toJson(const design::Box& b) {
  if (b.empty) return {{"empty", true}};
  return {{"lower", vec(b.lower)}, {"upper", vec(b.upper)}, {"facets", b.facets}};
}

json toJson(const design::LevelReport& r) {
  json j = {{"name", r.name},
            {"model", r.model},
            {"linear", r.linear},
            {"horizon", r.horizon},
            {"blocking", r.blocking},
            {"update_every", r.updateEvery},
            {"target", vec(r.target)},
            {"K", toJson(r.K)},
            {"K_terminal", toJson(r.Kf)},
            {"P", toJson(r.P)},
            {"tube", toJson(r.tube)},
            {"tube_box", toJson(r.tubeBox)},
            {"tube_support", {{"max_abs_e", vec(r.maxAbsE)}, {"max_abs_Ke", vec(r.maxAbsKe)}}},
            {"tube_vertices", toJson(r.tubeVertices)},
            {"tube_projections", json::object()},
            {"tightened_state_box", toJson(r.tightenedState)},
            {"tightened_input_box", toJson(r.tightenedInput)}};
  for (const auto& [key, poly] : r.tubeProjections) j["tube_projections"][key] = toJson(poly);
  if (r.compensationInputBound) j["compensated_ancillary_input_bound"] = vec(*r.compensationInputBound);
  if (r.terminalBox) {
    j["terminal_box"] = toJson(*r.terminalBox);
    j["terminal_vertices"] = toJson(r.terminalVertices);
  }
  if (const auto& ep = r.epStability) {
    json e = {{"checked_against", ep->checkedAgainst}, {"horizon", ep->horizon}, {"shown", ep->shown}};
    if (!ep->reason.empty()) e["reason"] = ep->reason;
    if (ep->verticesChecked >= 0) {
      e["vertices_checked"] = ep->verticesChecked;
      e["vertices_steerable"] = ep->verticesSteerable;
      if (!ep->shown) {
        json failing = json::array();
        for (const auto& v : ep->verticesNotSteerable) failing.push_back(vec(v));
        e["vertices_not_steerable"] = failing;
      }
    }
    j["ep_stability"] = e;
  }
  return j;
}

json toJson(const design::ControllerReport& r) {
  json j = {{"controller", r.controller}, {"type", r.type}, {"levels", json::array()}};
  for (const auto& l : r.levels) j["levels"].push_back(toJson(l));
  if (r.secondary) j["secondary"] = toJson(*r.secondary);
  if (r.ray)
    j["ray_distance"] = {{"direction", vec(r.ray->direction)}, {"distance", r.ray->distance}, {"nearest", r.ray->nearest}, {"feasible_at_origin", r.ray->feasibleAtOrigin},
                         {"x0_distance", r.ray->x0Distance}, {"x0_feasible", r.ray->x0Feasible}};
  if (r.controllableVertices) j["controllable_set_vertices"] = toJson(*r.controllableVertices);
  if (r.childControllableVertices) j["child_controllable_set_vertices"] = toJson(*r.childControllableVertices);
  if (!r.resolveTrigger.empty()) j["resolve_trigger"] = r.resolveTrigger;
  return j;
}

}  // namespace pcmpc::io
