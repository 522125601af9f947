#pragma once
// The model file (DESIGN.md, "Model file"): what float-ident writes and the runtime reads.
//
// Format "float-wrench-model", version 1. Input variables are the six actuator inputs
// (fixed indices 0..5, kInputNames); auxiliary variables (battery voltage, temperature, ...)
// that an extended model uses follow, in the order of the file's "auxiliary" array.
// Parsing validates everything the runtime relies on: format and version, finite numbers,
// known variables in every monomial, odd-symmetry declarations that the terms honour.
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/model/polynomial.h"

namespace flt {

inline constexpr const char* kModelFormat = "float-wrench-model";
inline constexpr int kModelVersion = 1;

struct VariableInfo {
  std::string name;
  std::string unit;
  double min = -std::numeric_limits<double>::infinity();  // physical range
  double max = std::numeric_limits<double>::infinity();
  double seen_min = std::numeric_limits<double>::quiet_NaN();  // range covered by the data
  double seen_max = std::numeric_limits<double>::quiet_NaN();
};

struct TermInfo {
  Monomial monomial;
  double coef = 0;
  double se = std::numeric_limits<double>::quiet_NaN();  // standard error, when fitted
};

struct ComponentInfo {
  std::string unit;
  std::string odd_in;               // variable name the component is odd in, or ""
  std::vector<std::string> inputs;  // variables its basis was built from
  std::vector<TermInfo> terms;      // kept terms only
  std::vector<std::string> pruned;  // monomials removed by pruning
  int basis_size = 0;
  int n = 0;
  double r2 = std::numeric_limits<double>::quiet_NaN();
  double r2_adj = std::numeric_limits<double>::quiet_NaN();
  double r2_cv = std::numeric_limits<double>::quiet_NaN();
  double rmse = std::numeric_limits<double>::quiet_NaN();
  double rmse_cv = std::numeric_limits<double>::quiet_NaN();
  bool robust = false;
  std::vector<std::string> warnings;
  nlohmann::json extra = nlohmann::json::object();  // tool-specific additions, kept verbatim
};

struct ModelFile {
  std::vector<VariableInfo> inputs;     // subset of kInputNames, in that order
  std::vector<VariableInfo> auxiliary;  // index kNumInputs + position
  double z_upper_m = 0.075;
  double z_lower_m = -0.105;
  std::map<std::string, ComponentInfo> components;
  nlohmann::json provenance = nlohmann::json::object();
  nlohmann::json extra = nlohmann::json::object();

  // Index of a variable name: inputs by kInputNames, auxiliaries after them; -1 if unknown.
  int index_of(std::string_view name) const;
  // All variable names by index (kInputNames, then auxiliaries).
  std::vector<std::string> variable_names() const;
  // Adds an auxiliary variable if absent; returns its index.
  int add_auxiliary(const VariableInfo& info);
};

bool ParseModelFile(std::string_view text, const std::string& source, ModelFile* out, std::string* error);
bool LoadModelFile(const std::string& path, ModelFile* out, std::string* error);
std::string SerializeModelFile(const ModelFile& model);
bool SaveModelFile(const std::string& path, const ModelFile& model, std::string* error);

// The runtime form of one component. Fails if it has more terms than kMaxTerms.
bool BuildPolynomial(const ComponentInfo& c, const ModelFile& model, Polynomial* out, std::string* error);

}  // namespace flt
