// Model files: round trip, and every kind of untrustworthy file is refused with a clear error.
#include <gtest/gtest.h>

#include "runtime/model/model_file.h"
#include "runtime/model/wrench_model.h"

namespace flt {
namespace {

std::string Minimal(const std::string& components, const std::string& extra = "") {
  return R"({"format": "float-wrench-model", "version": 1, "auxiliary": [{"name": "vbat", "unit": "V"}],)" + extra +
         R"("components": )" + components + "}";
}

std::string ParseErr(const std::string& text) {
  ModelFile m;
  std::string err;
  EXPECT_FALSE(ParseModelFile(text, "m.json", &m, &err)) << text;
  return err;
}

TEST(ModelFile, RoundTrip) {
  const std::string text = Minimal(R"({"Fz": {"r2": 0.99, "rmse": 0.1, "n": 10, "terms": [
      {"monomial": "1", "coef": -1.5}, {"monomial": "eta1^2*eta2", "coef": 3.25, "se": 0.01},
      {"monomial": "eta1*vbat", "coef": 0.5}]}})");
  ModelFile m;
  std::string err;
  ASSERT_TRUE(ParseModelFile(text, "m.json", &m, &err)) << err;
  ModelFile back;
  ASSERT_TRUE(ParseModelFile(SerializeModelFile(m), "again", &back, &err)) << err;
  ASSERT_EQ(back.components["Fz"].terms.size(), 3u);
  EXPECT_EQ(back.components["Fz"].terms[1].coef, 3.25);
  EXPECT_EQ(FormatMonomial(back.components["Fz"].terms[1].monomial, back.variable_names()), "eta1^2*eta2");
  EXPECT_EQ(FormatMonomial(back.components["Fz"].terms[2].monomial, back.variable_names()), "eta1*vbat");
  Polynomial p;
  ASSERT_TRUE(BuildPolynomial(back.components["Fz"], back, &p, &err));
  double x[kMaxVars] = {0.5, 0.4, 0, 0, 0, 0, 16.0};
  EXPECT_DOUBLE_EQ(p.Eval(x), -1.5 + 3.25 * 0.25 * 0.4 + 0.5 * 0.5 * 16.0);
}

TEST(ModelFile, RefusesWhatTheRuntimeCannotTrust) {
  // A syntax error names file, line and column (the parser stops at the 'x' on line 2).
  EXPECT_EQ(ParseErr("{\n  x").rfind("m.json:2:3: JSON syntax error", 0), 0u) << ParseErr("{\n  x");
  EXPECT_NE(ParseErr("{").find("JSON syntax error"), std::string::npos);
  EXPECT_NE(ParseErr(R"({"format": "other", "version": 1})").find("not a model file"), std::string::npos);
  EXPECT_NE(ParseErr(R"({"format": "float-wrench-model", "version": 7, "components": {}})").find("unsupported version 7"),
            std::string::npos);
  EXPECT_NE(ParseErr(Minimal("{}")).find("at least one component"), std::string::npos);
  EXPECT_NE(ParseErr(Minimal(R"({"Fz": {"r2": 1, "rmse": 0, "n": 1, "terms": [{"monomial": "eta7", "coef": 1}]}})"))
                .find("components.Fz.terms[0]: unknown variable 'eta7'"),
            std::string::npos);
  EXPECT_NE(ParseErr(Minimal(R"({"Fz": {"r2": 1, "rmse": 0, "n": 1, "terms": [{"monomial": "eta1", "coef": null}]}})"))
                .find("missing number 'coef'"),
            std::string::npos);
  EXPECT_NE(ParseErr(Minimal(R"({"Fz": {"rmse": 0, "n": 1, "terms": []}})")).find("missing number 'r2'"), std::string::npos);
  EXPECT_NE(ParseErr(Minimal(R"({"Fx_upper": {"r2": 1, "rmse": 0, "n": 1, "odd_in": "theta1", "terms": [{"monomial": "eta1", "coef": 1}]}})"))
                .find("does not contain 'theta1'"),
            std::string::npos);
  EXPECT_NE(ParseErr(Minimal(R"({"Fz": {"r2": 1, "rmse": 0, "n": 1, "terms": [{"monomial": "eta1^9", "coef": 1}]}})"))
                .find("bad power"),
            std::string::npos);
  // A number too large for a double is refused where it stands.
  const std::string big = Minimal(R"({"Fz": {"r2": 1, "rmse": 0, "n": 1, "terms": [{"monomial": "eta1", "coef": 1e999}]}})");
  const std::string col = std::to_string(big.find("1e999") + 1);
  EXPECT_EQ(ParseErr(big).rfind("m.json:1:" + col + ": JSON number error: number overflow", 0), 0u) << ParseErr(big);
}

TEST(WrenchModel, RefusesIncompleteModelsAndMissingAuxiliaries) {
  ModelFile m;
  std::string err;
  ASSERT_TRUE(ParseModelFile(Minimal(R"({"Fz": {"r2": 1, "rmse": 0, "n": 1, "terms": [{"monomial": "eta1", "coef": 1}]}})"),
                             "m.json", &m, &err));
  WrenchModel w;
  EXPECT_FALSE(w.Configure(m, &err));
  EXPECT_NE(err.find("no component 'Tz'"), std::string::npos) << err;
  const std::string comps = R"({"Fz": {"r2": 1, "rmse": 0, "n": 1, "terms": [{"monomial": "eta1*vbat", "coef": 1}]},
     "Tz": {"r2": 1, "rmse": 0, "n": 1, "terms": [{"monomial": "eta1", "coef": 0.1}]},
     "Fx_upper": {"r2": 1, "rmse": 0, "n": 1, "odd_in": "theta1", "terms": [{"monomial": "theta1", "coef": 0.1}]},
     "Fx_lower": {"r2": 1, "rmse": 0, "n": 1, "odd_in": "theta2", "terms": [{"monomial": "theta2*eta1", "coef": 0.1}]}})";
  ASSERT_TRUE(ParseModelFile(Minimal(comps), "m.json", &m, &err)) << err;
  ASSERT_TRUE(w.Configure(m, &err)) << err;
  double u[6] = {0.5, 0.5, 10, -10, 20, 0}, wr[6];
  EXPECT_EQ(w.Wrench(u, nullptr, wr), EvalStatus::kMissingAuxiliary);
  const double vbat = 16;
  ASSERT_EQ(w.Wrench(u, &vbat, wr), EvalStatus::kOk);
  EXPECT_DOUBLE_EQ(wr[2], 8.0);
  EXPECT_DOUBLE_EQ(wr[0], 0.1 * 10 + 0.1 * -10 * 0.5);
  EXPECT_DOUBLE_EQ(wr[1], 0.1 * 20);
  // A component using an input the composition does not allow for it is refused.
  const std::string bad = R"({"Fz": {"r2": 1, "rmse": 0, "n": 1, "terms": []}, "Tz": {"r2": 1, "rmse": 0, "n": 1, "terms": []},
     "Fx_upper": {"r2": 1, "rmse": 0, "n": 1, "terms": [{"monomial": "theta2", "coef": 0.1}]},
     "Fx_lower": {"r2": 1, "rmse": 0, "n": 1, "terms": []}})";
  ASSERT_TRUE(ParseModelFile(Minimal(bad), "m.json", &m, &err)) << err;
  EXPECT_FALSE(w.Configure(m, &err));
  EXPECT_NE(err.find("Fx_upper uses input 'theta2'"), std::string::npos) << err;
}

}  // namespace
}  // namespace flt
