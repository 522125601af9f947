#include "runtime/model/wrench_model.h"

#include <algorithm>

namespace flt {

bool WrenchModel::Configure(const ModelFile& model, std::string* error) {
  configured_ = false;
  struct Need {
    const char* name;
    Polynomial* poly;
    std::vector<int> allowed;
  };
  const std::vector<Need> needs = {
      {"Fz", &fz_, {kEta1, kEta2, kTheta1, kTheta2, kDelta1, kDelta2}},
      {"Tz", &tz_, {kEta1, kEta2, kTheta1, kTheta2, kDelta1, kDelta2}},
      {"Fx_upper", &fxu_, {kEta1, kEta2, kTheta1}},
      {"Fx_lower", &fxl_, {kEta1, kEta2, kTheta2}},
  };
  for (const auto& need : needs) {
    auto it = model.components.find(need.name);
    if (it == model.components.end()) {
      *error = std::string("model has no component '") + need.name +
               "': the 6-DoF wrench needs Fz, Tz, Fx_upper and Fx_lower";
      return false;
    }
    if (!BuildPolynomial(it->second, model, need.poly, error)) {
      *error = std::string("component ") + need.name + ": " + *error;
      return false;
    }
    for (int v = 0; v < kNumInputs; ++v) {
      bool ok = std::find(need.allowed.begin(), need.allowed.end(), v) != need.allowed.end();
      if (!ok && need.poly->Uses(v)) {
        *error = std::string("component ") + need.name + " uses input '" + kInputNames[v] +
                 "', which the wrench composition does not allow for it";
        return false;
      }
    }
  }
  z_upper_ = model.z_upper_m;
  z_lower_ = model.z_lower_m;
  num_aux_ = static_cast<int>(model.auxiliary.size());
  aux_names_.clear();
  for (const auto& a : model.auxiliary) aux_names_.push_back(a.name);
  configured_ = true;
  return true;
}

EvalStatus WrenchModel::WrenchJacobian(const Vec6& u, const double* aux, Vec6* w, Mat6* J) const {
  if (!configured_) return EvalStatus::kNotConfigured;
  if (num_aux_ > 0 && aux == nullptr) return EvalStatus::kMissingAuxiliary;
  double x[kMaxVars] = {};
  for (int i = 0; i < kNumInputs; ++i) x[i] = u[i];
  for (int i = 0; i < num_aux_; ++i) x[kNumInputs + i] = aux[i];
  double gxu[kMaxVars], gxl[kMaxVars], gyu[kMaxVars], gyl[kMaxVars], gz[kMaxVars], gt[kMaxVars];
  const double fxu = fxu_.EvalGrad(x, gxu), fxl = fxl_.EvalGrad(x, gxl);
  const double fz = fz_.EvalGrad(x, gz), tz = tz_.EvalGrad(x, gt);
  x[kTheta1] = u[kDelta1];
  x[kTheta2] = u[kDelta2];
  const double fyu = fxu_.EvalGrad(x, gyu), fyl = fxl_.EvalGrad(x, gyl);
  // In the Fy evaluation the theta slots carry delta: move those derivatives to delta.
  gyu[kDelta1] = gyu[kTheta1];
  gyu[kTheta1] = 0;
  gyl[kDelta2] = gyl[kTheta2];
  gyl[kTheta2] = 0;
  const double zu = z_upper_, zl = z_lower_;
  (*w) << fxu + fxl, fyu + fyl, fz, -(zu * fyu + zl * fyl), zu * fxu + zl * fxl, tz;
  for (int j = 0; j < kNumInputs; ++j) {
    (*J)(0, j) = gxu[j] + gxl[j];
    (*J)(1, j) = gyu[j] + gyl[j];
    (*J)(2, j) = gz[j];
    (*J)(3, j) = -(zu * gyu[j] + zl * gyl[j]);
    (*J)(4, j) = zu * gxu[j] + zl * gxl[j];
    (*J)(5, j) = gt[j];
  }
  return EvalStatus::kOk;
}

}  // namespace flt
