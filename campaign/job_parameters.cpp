#include "campaign/job_parameters.hpp"

namespace grains::campaign {

namespace {
double number_at(const nlohmann::json& o, const char* key) {
  const auto it = o.find(key);
  return it != o.end() && it->is_number() ? it->get<double>() : 0.0;
}
}  // namespace

ProtocolParameters protocol_parameters(const nlohmann::json& scene) {
  static const nlohmann::json empty = nlohmann::json::object();
  const nlohmann::json& pr = scene.contains("protocol") && scene["protocol"].is_object() ? scene["protocol"]
                             : scene.is_object()                                          ? scene
                                                                                          : empty;
  ProtocolParameters p;
  p.type = pr.value("type", "");
  p.shear_rate = pr.contains("shear_rate") ? number_at(pr, "shear_rate") : number_at(pr, "initial_shear_rate");
  p.phi = p.type == "fixed_normal_stress" ? number_at(pr, "start_phi") : number_at(pr, "phi");
  p.sigma_yy = number_at(pr, "sigma_yy");
  p.sigma_xy = number_at(pr, "sigma_xy");
  return p;
}

std::string ProtocolParameters::held_stress() const {
  if (type == "fixed_normal_stress") return "sigma_yy";
  if (type == "fixed_shear_stress") return "sigma_xy";
  return "";
}

double ProtocolParameters::held_set_point() const {
  return type == "fixed_normal_stress" ? sigma_yy : type == "fixed_shear_stress" ? sigma_xy : 0.0;
}

}  // namespace grains::campaign
