// The model report: it recomputes what the fit reported, its envelope is right on a model with
// a known answer, user text cannot reach gnuplot as commands, a missing engine is a clear
// error, and the page renders in a browser with every figure drawn and nothing fetched.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "ident/io/bench_log.h"
#include "ident/io/sha256.h"
#include "ident/report/envelope.h"
#include "ident/report/gnuplot.h"
#include "ident/report/html.h"
#include "ident/report/model_report.h"
#include "ident/report/model_samples.h"
#include "ident/report/plots.h"
#include "runtime/model/model_file.h"
#include "tests/report_browser.h"
#include "tests/test_util.h"

namespace flt {
namespace {

using report::ComponentSamples;

const std::string kData = std::string(FLOAT_SOURCE_DIR) + "/data/";

struct Shipped {
  ModelFile model;
  CsvTable log;
  std::string log_text;
};

Shipped LoadShipped() {
  Shipped s;
  std::string err;
  EXPECT_TRUE(LoadModelFile(kData + "model.json", &s.model, &err)) << err;
  EXPECT_TRUE(ReadWholeFile(kData + "bench_log.csv", &s.log_text, &err)) << err;
  EXPECT_TRUE(ParseBenchLog(s.log_text, kData + "bench_log.csv", &s.log, &err)) << err;
  return s;
}

// The report recomputes R^2 and RMSE from the model file and the log on the rows the fit used
// (vertical-rig rows, split pairs): on the shipped pair they must equal the figures the fit
// stored. Same rows and the same arithmetic up to summation order: agreement to 1e-9.
TEST(ReportSamples, ReproduceTheFitStatisticsOnTheFittedLog) {
  const Shipped s = LoadShipped();
  report::SampleSet set;
  std::string err;
  ASSERT_TRUE(report::ComputeSamples(s.model, s.log, &set, &err)) << err;
  std::set<std::string> seen;
  for (const auto& c : set.components) {
    seen.insert(c.name);
    if (!s.model.components.count(c.name)) continue;
    const ComponentInfo& info = s.model.components.at(c.name);
    ASSERT_FALSE(info.robust) << "the shipped model is an ordinary fit";
    EXPECT_EQ(int(c.n()), info.n) << c.name;
    EXPECT_NEAR(c.r2(), info.r2, 1e-9) << c.name;
    EXPECT_NEAR(c.rmse(), info.rmse, 1e-9 * std::max(1.0, info.rmse)) << c.name;
  }
  for (const char* n : {"Fz", "Tz", "Fx_upper", "Fx_lower", "Fx (composed)"}) EXPECT_TRUE(seen.count(n)) << n;
}

// An extended model needs its auxiliary channels in the log; without them the report is
// refused with the channel's name instead of predicting with a made-up value.
TEST(ReportSamples, ModelUsingAChannelTheLogLacksIsRefusedByName) {
  Shipped s = LoadShipped();
  VariableInfo hum;
  hum.name = "humidity";
  hum.unit = "%";
  const int v = s.model.add_auxiliary(hum);
  s.model.components.at("Fz").terms.push_back({MakeMonomial({{v, 1}}), 0.01, NAN});
  report::SampleSet set;
  std::string err;
  EXPECT_FALSE(report::ComputeSamples(s.model, s.log, &set, &err));
  EXPECT_NE(err.find("'humidity'"), std::string::npos) << err;
  // With the channel in the log, the term is evaluated from it: Fz predictions move by 0.01*h.
  report::SampleSet base;
  ASSERT_TRUE(report::ComputeSamples(LoadShipped().model, s.log, &base, &err)) << err;
  s.log.add_column("humidity", std::vector<double>(s.log.rows(), 50.0));
  ASSERT_TRUE(report::ComputeSamples(s.model, s.log, &set, &err)) << err;
  ASSERT_EQ(set.components[0].name, "Fz");
  EXPECT_NEAR(set.components[0].predicted[7] - base.components[0].predicted[7], 0.5, 1e-9);
}

// Refitting the model's own kept terms on the rows it was fitted on gives back its residuals
// (least squares is unique); adding a term can only lower the residual sum of squares (nested
// least squares). This is what the "after" of a finding's evidence plot rests on.
TEST(ReportSamples, RefitOfKeptTermsReproducesTheModelAndExtraTermsNeverHurt) {
  const Shipped s = LoadShipped();
  report::SampleSet set;
  std::string err;
  ASSERT_TRUE(report::ComputeSamples(s.model, s.log, &set, &err)) << err;
  for (const auto& c : set.components) {
    if (!s.model.components.count(c.name)) continue;
    std::vector<std::string> terms;
    for (const auto& t : s.model.components.at(c.name).terms)
      terms.push_back(FormatMonomial(t.monomial, s.model.variable_names()));
    std::vector<double> same, more;
    ASSERT_TRUE(report::RefitResiduals(c, terms, {}, &same, &err)) << c.name << ": " << err;
    const std::vector<double> r = c.residuals();
    double rss = 0, rss_more = 0;
    for (size_t i = 0; i < r.size(); ++i) {
      EXPECT_NEAR(same[i], r[i], 1e-6 * c.rmse()) << c.name << " row " << i;
      rss += r[i] * r[i];
    }
    const std::string extra = c.name == "Fx_upper" ? "theta1^3" : (c.name == "Fx_lower" ? "theta2^3" : "vbat");
    ASSERT_TRUE(report::RefitResiduals(c, terms, {extra}, &more, &err)) << err;
    for (double v : more) rss_more += v * v;
    EXPECT_LE(rss_more, rss * (1 + 1e-12)) << c.name;
  }
  // A term over a variable the log does not have is refused with its name.
  std::vector<double> out;
  EXPECT_FALSE(report::RefitResiduals(set.components[0], {"1"}, {"humidity"}, &out, &err));
  EXPECT_NE(err.find("humidity"), std::string::npos) << err;
}

// A linear model whose envelope is known by hand:
//   Fz = 20 eta1 + 20 eta2, Fx_upper = 0.1 theta1, Fx_lower = 0.05 theta2, Tz = 0.01 eta1,
//   box: eta 0.4..0.6, deflections -40..40 deg, z_upper 0.075 m, z_lower -0.105 m.
// Then Fz spans 16..24 N, max Fx = 0.1*40 + 0.05*40 = 6 N (grid corners, exact), max |Ty| =
// 0.075*4 + 0.105*2 = 0.51 N*m. Balanced (Ty = 0): theta2 = (0.075*0.1)/(0.105*0.05) theta1
// = 1.4286 theta1, limited by |theta2| <= 40, so theta1 <= 28 and Fx <= 2.8 + 2.0 = 4.8 N;
// the scan over theta1 has 4*levels steps (80/20 = 4 deg) and the balanced Fx rises
// 0.1 + 0.05*1.4286 = 0.171 N per deg of theta1, so the grid value lies within 0.69 N below
// 4.8 N (and never above); here theta1 = 28 is a grid point, so it is reached exactly.
TEST(ReportEnvelope, LinearModelHasTheHandDerivedEnvelope) {
  ModelFile m;
  std::string err;
  ASSERT_TRUE(LoadModelFile(kData + "model.json", &m, &err)) << err;
  for (auto& v : m.inputs) {
    const bool eta = v.name.rfind("eta", 0) == 0;
    v.seen_min = eta ? 0.4 : -40;
    v.seen_max = eta ? 0.6 : 40;
  }
  m.z_upper_m = 0.075;
  m.z_lower_m = -0.105;
  auto set = [&](const char* name, std::vector<TermInfo> terms) { m.components[name].terms = std::move(terms); };
  set("Fz", {{MakeMonomial({{kEta1, 1}}), 20, NAN}, {MakeMonomial({{kEta2, 1}}), 20, NAN}});
  set("Tz", {{MakeMonomial({{kEta1, 1}}), 0.01, NAN}});
  set("Fx_upper", {{MakeMonomial({{kTheta1, 1}}), 0.1, NAN}});
  set("Fx_lower", {{MakeMonomial({{kTheta2, 1}}), 0.05, NAN}});
  report::EnvelopeOptions opt;
  opt.levels = 5;
  opt.hover_fz_n = 20;
  report::WrenchEnvelope env;
  ASSERT_TRUE(report::ComputeEnvelope(m, opt, &env, &err)) << err;
  EXPECT_EQ(env.evaluations, 5 * 5 * 5 * 5 * 5 * 5);
  EXPECT_NEAR(env.min[2], 16, 1e-9);
  EXPECT_NEAR(env.max[2], 24, 1e-9);
  EXPECT_NEAR(env.max[0], 6, 1e-9);
  EXPECT_NEAR(env.min[1], -6, 1e-9);
  EXPECT_NEAR(env.max[4], 0.51, 1e-9);
  EXPECT_NEAR(env.hover_max[0], 6, 1e-9);  // Fz does not depend on the deflections here
  double bal = -INFINITY;
  for (double v : env.bal_fx_max)
    if (std::isfinite(v)) bal = std::max(bal, v);
  EXPECT_LE(bal, 4.8 + 1e-9);
  EXPECT_GE(bal, 4.8 - 0.69);
  EXPECT_NEAR(bal, 4.8, 1e-6);                   // the grid point theta1 = 28, theta2 = 40 (a root on the box edge)
  EXPECT_NEAR(env.hover_bal_fx_max, bal, 1e-9);  // Fz is independent of theta: every bin balances alike
}

// File names and column names are user text: none of it may act as a gnuplot command.
TEST(ReportGnuplot, UserTextStaysText) {
  test::TempDir tmp;
  const std::string victim = tmp.file("pwned");
  const std::string evil = "a'; system('touch " + victim + "'); print '\n`touch " + victim + "` @x $y \\";
  report::Plot p;
  p.title = evil;
  p.xlabel = evil;
  report::Series s;
  s.title = evil;
  s.x = {1, 2, 3};
  s.y = {1, 4, 9};
  p.series = {s};
  std::vector<std::string> svgs;
  std::string err;
  ASSERT_TRUE(report::RenderSvgs({report::SinglePlot(p, 400, 300)}, {}, &svgs, &err)) << err;
  EXPECT_FALSE(test::FileExists(victim));
  EXPECT_NE(svgs[0].find("system("), std::string::npos) << "the title is drawn as text";
}

TEST(ReportGnuplot, MissingEngineNamesTheDebianPackage) {
  report::GnuplotOptions opt;
  opt.executable = "gnuplot-not-installed-here";
  std::vector<std::string> svgs;
  std::string err;
  EXPECT_FALSE(report::RenderSvgs({report::GnuplotFigure{}}, opt, &svgs, &err));
  EXPECT_NE(err.find("gnuplot-nox"), std::string::npos) << err;
  // The command line tool: the same message, exit status 1, no report written.
  test::TempDir tmp;
  const auto r = test::RunTool("float-ident", "report '" + kData + "model.json' '" + kData + "bench_log.csv' -o '" +
                                                  tmp.file("r.html") + "' --gnuplot /nonexistent/gnuplot");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("gnuplot-nox"), std::string::npos) << r.out;
  EXPECT_FALSE(test::FileExists(tmp.file("r.html")));
}

// gnuplot defines the same symbol ids in every SVG; inlined side by side they must not collide.
TEST(ReportHtml, InlinedFiguresHaveUniqueIdsAndResolvableReferences) {
  report::HtmlPage page("t", "s");
  for (int i = 0; i < 3; ++i) {
    report::Plot p;
    report::Series s;
    s.x = {1, 2};
    s.y = {2, 1};
    p.series = {s};
    page.Figure(report::SinglePlot(p, 300, 200), "figure");
  }
  std::string html, err;
  ASSERT_TRUE(page.Render({}, &html, &err)) << err;
  std::multiset<std::string> ids;
  std::set<std::string> refs;
  for (size_t p = html.find(" id="); p != std::string::npos; p = html.find(" id=", p + 4)) {
    const char q = html[p + 4];
    ids.insert(html.substr(p + 5, html.find(q, p + 5) - p - 5));
  }
  for (size_t p = html.find("href='#"); p != std::string::npos; p = html.find("href='#", p + 7))
    refs.insert(html.substr(p + 7, html.find('\'', p + 7) - p - 7));
  for (const auto& id : ids) EXPECT_EQ(ids.count(id), 1u) << id;
  for (const auto& r : refs) EXPECT_EQ(ids.count(r), 1u) << "dangling reference #" << r;
  EXPECT_FALSE(refs.empty());
  EXPECT_EQ(html.find("<?xml"), std::string::npos);
}

// The whole report for the shipped data with a findings file, rendered by the CLI and opened
// in headless Chromium (one launch): every figure present and drawn, no error, nothing fetched
// (self-contained). The screenshot is kept in <build>/test-artifacts/model-report.png.
TEST(ReportModel, RendersInABrowserWithEveryFigureAndNoErrors) {
  if (!test::FileExists(test::kChromium))
    GTEST_SKIP() << "chromium not installed (Debian package chromium; scripts/setup.sh installs it)";
  test::TempDir tmp;
  // One finding in the diagnose format with the terms to refit, one with evidence arrays.
  test::WriteFile(tmp.file("findings.json"), R"({"format": "float-diagnose", "version": 1, "findings": [
    {"component": "Fx_upper", "cause": "stall of the upper surface at large deflection",
     "variables": ["theta1"], "terms": ["theta1^3"], "family": "higher_order",
     "heldout": {"rmse_before": 0.095, "rmse_after": 0.06, "r2_before": 0.985, "r2_after": 0.994},
     "evidence": {"test": "nested F-test", "p_value": 1e-9}},
    {"component": "Fz", "cause": "battery sag", "variables": ["vbat"], "terms": ["vbat"],
     "heldout": {"rmse_before": 0.1, "rmse_after": 0.09, "r2_before": 0.99, "r2_after": 0.992},
     "evidence": {"variable": "vbat", "x": [15.5, 15.6, 15.7], "before": [0.1, 0.0, -0.1], "after": [0.01, 0.0, -0.01]}}
  ]})");
  const std::string out = tmp.file("report.html");
  const auto r = test::RunTool("float-ident", "report '" + kData + "model.json' '" + kData + "bench_log.csv' -o '" +
                                                  out + "' --findings '" + tmp.file("findings.json") + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  const std::string html = test::ReadFile(out);
  // Figures: 5 scatter, 5 histogram, 5 residual grids, 3 envelope, 2 findings.
  const int expected = 5 + 5 + 5 + 3 + 2;
  EXPECT_NE(r.out.find("(" + std::to_string(expected) + " figures"), std::string::npos) << r.out;
  for (const char* s : {"Summary", "Measured against predicted", "Kept and pruned terms", "Attainable wrench",
                        "Diagnose findings", "stall of the upper surface", "Provenance", "sha256"})
    EXPECT_NE(html.find(s), std::string::npos) << s;
  const std::string png = test::ArtifactDir() + "/model-report.png";
  test::WriteFile(test::ArtifactDir() + "/model-report.html", html);  // kept beside the screenshot
  const auto b = test::RenderInChromium(out, png, 1300, 2400);
  ASSERT_TRUE(b.ran) << b.why;
  test::ExpectDrawnSelfContainedReadable(b, png, expected);
}

}  // namespace
}  // namespace flt
