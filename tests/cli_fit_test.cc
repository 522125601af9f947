// float-ident as a user runs it: the shipped data fits to the paper's quality, bad input
// fails with a clear message, a non-zero status and no output file.
#include <gtest/gtest.h>

#include "runtime/model/model_file.h"
#include "tests/test_util.h"

namespace flt {
namespace {

using test::RunTool;
using test::TempDir;

TEST(CliFit, ShippedLogFitsWithTheTableAndAModelFile) {
  TempDir dir;
  const std::string out = dir.file("model.json");
  auto r = RunTool("float-ident", "fit " + std::string(FLOAT_SOURCE_DIR) + "/data/bench_log.csv -o " + out);
  ASSERT_EQ(r.status, 0) << r.out;
  for (const char* s : {"component", "terms", "adj R2", "CV R2", "RMSE", "Fz", "Tz", "Fx_upper", "Fx_lower"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
  ModelFile m;
  std::string err;
  ASSERT_TRUE(LoadModelFile(out, &m, &err)) << err;
  for (const auto& [name, c] : m.components) {
    EXPECT_GT(c.r2, 0.93) << name;
    EXPECT_LT(c.terms.size(), static_cast<size_t>(c.basis_size) + 1) << name;
  }
  EXPECT_EQ(m.provenance["data_sha256"].get<std::string>().size(), 64u);
  auto show = RunTool("float-ident", "show " + out);
  EXPECT_EQ(show.status, 0) << show.out;
  EXPECT_NE(show.out.find("odd in theta1"), std::string::npos) << show.out;
}

TEST(CliFit, BadInputFailsWithoutOutputFile) {
  TempDir dir;
  const std::string log = dir.file("bad.csv"), out = dir.file("model.json");
  test::WriteFile(log, "eta1,eta2,Fz\n0.5,0.5,18\n0.5,x,18\n");
  auto r = RunTool("float-ident", "fit " + log + " -o " + out);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find(log + ":3:5: non-numeric value 'x' in column 'eta2'"), std::string::npos) << r.out;
  EXPECT_FALSE(test::FileExists(out));
  // An existing model file is not replaced by a failed run.
  test::WriteFile(out, "previous");
  r = RunTool("float-ident", "fit " + log + " -o " + out);
  EXPECT_NE(r.status, 0);
  EXPECT_EQ(test::ReadFile(out), "previous");
}

TEST(CliFit, SteadyThenFitFromARawLog) {
  TempDir dir;
  auto r = RunTool("float-ident", "simulate-bench --raw --vertical 40 --lateral 4 --unsettled-every 10 -o " + dir.file("raw.csv"));
  ASSERT_EQ(r.status, 0) << r.out;
  r = RunTool("float-ident", "steady " + dir.file("raw.csv") + " -o " + dir.file("steady.csv"));
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("68 setpoints: 62 kept, 6 dropped"), std::string::npos) << r.out;
  r = RunTool("float-ident", "fit " + dir.file("steady.csv") + " -o " + dir.file("m.json"));
  EXPECT_EQ(r.status, 0) << r.out;
}

}  // namespace
}  // namespace flt
