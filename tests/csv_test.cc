// Bench-log reading: every bad input gives an error naming file, line and column.
#include <gtest/gtest.h>

#include <cmath>

#include "ident/io/bench_log.h"
#include "runtime/io/csv_table.h"

namespace flt {
namespace {

std::string Err(const std::string& text) {
  CsvTable t;
  std::string err;
  EXPECT_FALSE(ParseBenchLog(text, "log.csv", &t, &err)) << text;
  return err;
}

const char* kHeader = "eta1,eta2,theta1,theta2,delta1,delta2,Fz,Tz,vbat\n";

TEST(BenchLog, ReadsValidLogWithCommentsCrlfBomAndAuxiliary) {
  std::string text = "\xEF\xBB\xBF# a comment\r\n" + std::string(kHeader) +
                     "0.5,0.5,10,-10,0,0,18.1,0.01,15.9\r\n"
                     "\n"
                     "0.45,0.55,0,0,5,5,17,,16.0\n";
  CsvTable t;
  std::string err;
  ASSERT_TRUE(ParseBenchLog(text, "log.csv", &t, &err)) << err;
  ASSERT_EQ(t.rows(), 2u);
  EXPECT_DOUBLE_EQ(t.col("Fz")[0], 18.1);
  EXPECT_TRUE(std::isnan(t.col("Tz")[1]));  // empty: not measured
  EXPECT_EQ(t.line_of_row[0], 3);
  EXPECT_EQ(t.line_of_row[1], 5);
  EXPECT_EQ(AuxiliaryNames(t), std::vector<std::string>{"vbat"});
}

TEST(BenchLog, NonNumericCellNamesLineAndColumn) {
  std::string e = Err(std::string(kHeader) + "0.5,0.5,10,-10,0,0,abc,0.01,15.9\n");
  EXPECT_NE(e.find("log.csv:2:20:"), std::string::npos) << e;
  EXPECT_NE(e.find("non-numeric"), std::string::npos) << e;
  EXPECT_NE(e.find("'Fz'"), std::string::npos) << e;
}

TEST(BenchLog, WrongColumnCount) {
  std::string e = Err(std::string(kHeader) + "0.5,0.5,10,-10,0,0,18\n");
  EXPECT_NE(e.find("log.csv:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("wrong column count"), std::string::npos) << e;
  e = Err(std::string(kHeader) + "0.5,0.5,10,-10,0,0,18,0,1,2\n");
  EXPECT_NE(e.find("wrong column count: 10 fields, the header has 9"), std::string::npos) << e;
}

TEST(BenchLog, MissingRequiredColumns) {
  EXPECT_NE(Err("eta2,Fz\n0.5,1\n").find("missing required column 'eta1'"), std::string::npos);
  EXPECT_NE(Err("eta1,vbat\n0.5,1\n").find("no measured column"), std::string::npos);
}

TEST(BenchLog, DuplicateColumnName) {
  std::string e = Err("eta1,Fz,Fz\n0.5,1,2\n");
  EXPECT_NE(e.find("log.csv:1:9:"), std::string::npos) << e;
  EXPECT_NE(e.find("duplicate column name 'Fz' (fields 2 and 3)"), std::string::npos) << e;
}

TEST(BenchLog, NanAndInfAreRefused) {
  EXPECT_NE(Err("eta1,Fz\n0.5,nan\n").find("log.csv:2:5: NaN"), std::string::npos);
  EXPECT_NE(Err("eta1,Fz\n0.5,-inf\n").find("Inf"), std::string::npos);
  EXPECT_NE(Err("eta1,Fz,vbat\n0.5,1,inf\n").find("Inf in column 'vbat'"), std::string::npos);
}

TEST(BenchLog, EmptyFileAndHeaderOnly) {
  EXPECT_NE(Err("").find("empty file"), std::string::npos);
  EXPECT_NE(Err("# only a comment\n").find("empty file"), std::string::npos);
  EXPECT_NE(Err("eta1,Fz\n").find("no data rows"), std::string::npos);
}

TEST(BenchLog, PhysicalRangesAreEnforced) {
  std::string e = Err("eta1,theta1,Fz\n1.2,0,1\n");
  EXPECT_NE(e.find("log.csv:2:1: value 1.2 in column 'eta1' is outside its physical range [0, 1]"), std::string::npos) << e;
  e = Err("eta1,theta1,Fz\n0.5,95,1\n");
  EXPECT_NE(e.find("log.csv:2:5:"), std::string::npos) << e;
  EXPECT_NE(e.find("[-90, 90] deg"), std::string::npos) << e;
}

TEST(BenchLog, EmptyInputCellAndRowWithoutMeasurement) {
  EXPECT_NE(Err("eta1,Fz\n,1\n").find("empty cell in column 'eta1'"), std::string::npos);
  EXPECT_NE(Err("eta1,Fz,Tz\n0.5,,\n").find("log.csv:2:1: row has no measurement"), std::string::npos);
}

TEST(BenchLog, TextAuxiliaryColumnIsDroppedAndReported) {
  CsvTable t;
  std::string err;
  ASSERT_TRUE(ParseBenchLog("eta1,Fz,note\n0.5,1,warm\n0.6,2,\n", "log.csv", &t, &err)) << err;
  EXPECT_FALSE(t.has("note"));
  EXPECT_EQ(t.dropped_text_columns, std::vector<std::string>{"note"});
}

TEST(Csv, FormatRoundTripsExactly) {
  CsvTable t;
  t.add_column("a", {0.1, 1.0 / 3.0, -2.5e-17, std::nan("")});
  t.add_column("b", {1, 2, 3, 4});
  t.line_of_row = {2, 3, 4, 5};
  std::string s = FormatCsv(t, {"hello"});
  CsvTable back;
  std::string err;
  ASSERT_TRUE(ParseCsv(s, "x", [](std::string_view) { return ColumnSpec{}; }, &back, &err)) << err;
  ASSERT_EQ(back.rows(), 4u);
  for (size_t r = 0; r < 3; ++r) EXPECT_EQ(back.cols[0][r], t.cols[0][r]);  // bit-exact
  EXPECT_TRUE(std::isnan(back.cols[0][3]));
}

}  // namespace
}  // namespace flt
