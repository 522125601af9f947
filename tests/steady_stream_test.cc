// The streaming steady-state extraction gives what the in-memory one gives, digit for digit,
// on logs with dropped (too short), unsettled and interrupted segments, a text auxiliary
// column and comments between rows, from plain, gzip and zstd files, on one or two threads;
// the recorder's step, settling and rig lines are honoured.
#include <gtest/gtest.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cmath>

#include "ident/io/bench_log.h"
#include "ident/io/progress.h"
#include "ident/steady.h"
#include "runtime/io/csv_reader.h"
#include "runtime/model/polynomial.h"
#include "sim/bench/bench_simulator.h"
#include "tests/test_util.h"

namespace flt {
namespace {

void WriteGz(const std::string& path, const std::string& text) {
  gzFile f = gzopen(path.c_str(), "wb");
  ASSERT_TRUE(f);
  ASSERT_EQ(gzwrite(f, text.data(), static_cast<unsigned>(text.size())), static_cast<int>(text.size()));
  gzclose(f);
}

void WriteZst(const std::string& path, const std::string& text) {
  std::string out(ZSTD_compressBound(text.size()), '\0');
  const size_t n = ZSTD_compress(out.data(), out.size(), text.data(), text.size(), 3);
  ASSERT_FALSE(ZSTD_isError(n));
  out.resize(n);
  test::WriteFile(path, out);
}

// A simulated raw log with every kind of segment: settled, unsettled (every 5th), one cut to
// fewer samples than a window needs, one interrupted in the middle of its window and the last
// one interrupted while settling; an "# event" line between rows; an auxiliary column that
// turns out to hold text in its last rows.
std::string MixedRawLog(size_t* longest_segment) {
  BenchOptions o;
  o.vertical_samples = 24;
  o.lateral_settings = 2;
  o.unsettled_every = 5;
  o.seed = 11;
  const CsvTable raw = SimulateRawBench(FloatAero{}, o);
  // Segment starts by the inputs.
  std::vector<size_t> starts = {0};
  for (size_t r = 1; r < raw.rows(); ++r)
    for (auto n : kInputNames)
      if (raw.col(n)[r] != raw.col(n)[r - 1]) {
        starts.push_back(r);
        break;
      }
  starts.push_back(raw.rows());
  const size_t per = starts[1] - starts[0];
  std::vector<bool> keep(raw.rows(), true);
  auto cut = [&](size_t seg, size_t kept_rows) {
    for (size_t r = starts[seg] + kept_rows; r < starts[seg + 1]; ++r) keep[r] = false;
  };
  const size_t settle_rows = static_cast<size_t>(0.5 * o.rate_hz);
  cut(3, settle_rows + 10);               // too short after the 0.5 s settling time
  cut(8, settle_rows + (per - settle_rows) / 2);  // interrupted mid-window
  cut(starts.size() - 2, settle_rows / 2);        // the log ends while settling
  *longest_segment = 0;
  for (size_t s = 0; s + 1 < starts.size(); ++s) {
    size_t n = 0;
    for (size_t r = starts[s]; r < starts[s + 1]; ++r) n += keep[r];
    *longest_segment = std::max(*longest_segment, n);
  }
  std::string text = "# simulated raw log\n";
  for (size_t c = 0; c < raw.names.size(); ++c) text += (c ? "," : "") + raw.names[c];
  text += ",note\n";
  size_t written = 0;
  const size_t kept_rows = static_cast<size_t>(std::count(keep.begin(), keep.end(), true));
  for (size_t r = 0; r < raw.rows(); ++r) {
    if (!keep[r]) continue;
    if (r == starts[12]) text += "# event t=12.000: reconnected\n\n";
    for (size_t c = 0; c < raw.names.size(); ++c) {
      if (c) text += ',';
      AppendNumber(&text, raw.cols[c][r]);
    }
    text += ++written > kept_rows - 200 ? ",n/a\n" : ",1.5\n";
  }
  return text;
}

std::string Describe(const SteadyReport& r) {
  std::string s = std::to_string(r.segments) + " segments, " + std::to_string(r.kept) + " kept\n";
  for (const auto& d : r.dropped) s += std::to_string(d.first_line) + ": " + d.reason + "\n";
  return s;
}

TEST(SteadyStream, SameAsInMemoryOnDroppedUnsettledAndInterruptedSegments) {
  size_t longest = 0;
  const std::string text = MixedRawLog(&longest);
  CsvTable raw, mem;
  SteadyReport mem_rep;
  std::string err;
  ASSERT_TRUE(ParseBenchLog(text, "raw.csv", &raw, &err)) << err;
  ASSERT_EQ(raw.dropped_text_columns, std::vector<std::string>{"note"});
  ASSERT_TRUE(ExtractSteady(raw, SteadyOptions{}, &mem, &mem_rep, &err)) << err;
  const std::string expected = FormatCsv(mem);
  const std::string expected_rep = Describe(mem_rep);
  // Every kind of drop is present.
  for (const char* why : {"too short", "not settled"}) EXPECT_NE(expected_rep.find(why), std::string::npos) << expected_rep;
  EXPECT_EQ(mem.find("note"), -1);

  test::TempDir d;
  // The same bytes under each name, so the sources (and the messages) are the same.
  struct Case {
    std::string name;
    int threads;
  };
  std::vector<Case> cases = {{"plain", 1}, {"plain", 2}, {"gz", 2}, {"zst", 1}};
  for (const auto& c : cases) {
    const std::string path = d.file("raw.csv");
    if (c.name == "plain") test::WriteFile(path, text);
    if (c.name == "gz") WriteGz(path, text);
    if (c.name == "zst") WriteZst(path, text);
    CsvTable st;
    SteadyReport rep;
    uint64_t calls = 0;
    ASSERT_TRUE(ExtractSteadyFromFile(path, SteadyOptions{}, c.threads, [&](uint64_t, uint64_t, uint64_t) { ++calls; },
                                      &st, &rep, &err))
        << c.name << ": " << err;
    EXPECT_EQ(FormatCsv(st), expected) << c.name << " threads " << c.threads;
    std::string got_rep = Describe(rep);
    // The in-memory reader saw source "raw.csv"; the file reader the path: compare the rest.
    EXPECT_EQ(got_rep, expected_rep) << c.name;
    EXPECT_EQ(rep.rows, raw.rows());
    EXPECT_EQ(rep.longest_segment_rows, longest);  // what the stream held at most
    EXPECT_GT(calls, 0u);
  }
}

TEST(SteadyStream, ErrorsNameFileLineAndColumnAndRowsWithoutMeasurementAreRefused) {
  test::TempDir d;
  const std::string path = d.file("raw.csv");
  std::string text = "# x\nt,eta1,Fz\n";
  for (int i = 0; i < 100000; ++i) text += std::to_string(i * 1e-3) + ",0.5,18\n";
  text += "100.1,0.5,1x\n";
  test::WriteFile(path, text);
  CsvTable st;
  SteadyReport rep;
  std::string err;
  for (int threads : {1, 2}) {
    EXPECT_FALSE(ExtractSteadyFromFile(path, SteadyOptions{}, threads, nullptr, &st, &rep, &err));
    EXPECT_NE(err.find(path + ":100003:11: non-numeric value '1x' in column 'Fz'"), std::string::npos) << err;
  }
  // An auxiliary column that holds text early is not checked later, even when a later chunk
  // is parsed (in parallel) before the text was seen: 1e999 there is no error.
  std::string aux = "t,eta1,Fz,vbat\n0,0.5,18,x\n";
  for (int i = 1; i < 60000; ++i) aux += std::to_string(i * 1e-3) + ",0.5,18," + (i == 59000 ? "1e999" : "12.5") + "\n";
  test::WriteFile(path, aux);
  for (int threads : {1, 2}) {
    ASSERT_TRUE(ExtractSteadyFromFile(path, SteadyOptions{}, threads, nullptr, &st, &rep, &err)) << err;
    EXPECT_FALSE(st.has("vbat"));
    EXPECT_EQ(rep.rows, 60000u);
  }
  test::WriteFile(path, "t,eta1,Fz\n0,0.5,1\n0.1,0.5,\n");
  EXPECT_FALSE(ExtractSteadyFromFile(path, SteadyOptions{}, 2, nullptr, &st, &rep, &err));
  EXPECT_NE(err.find(path + ":3:1: row has no measurement"), std::string::npos) << err;
  test::WriteFile(path, "t,eta2,Fz\n0,0.5,1\n");
  EXPECT_FALSE(ExtractSteadyFromFile(path, SteadyOptions{}, 2, nullptr, &st, &rep, &err));
  EXPECT_NE(err.find("missing required column 'eta1'"), std::string::npos) << err;
  // A compressed file cut short is an error, not a shorter log.
  WriteGz(path, text);
  std::string gz = test::ReadFile(path);
  test::WriteFile(path, gz.substr(0, gz.size() / 2));
  EXPECT_FALSE(ExtractSteadyFromFile(path, SteadyOptions{}, 2, nullptr, &st, &rep, &err));
  EXPECT_NE(err.find("truncated gzip"), std::string::npos) << err;
  WriteZst(path, text);
  std::string zst = test::ReadFile(path);
  test::WriteFile(path, zst.substr(0, zst.size() / 2));
  EXPECT_FALSE(ExtractSteadyFromFile(path, SteadyOptions{}, 1, nullptr, &st, &rep, &err));
  EXPECT_NE(err.find("truncated zstd"), std::string::npos) << err;
}

// The recorder's layout: step, settling (1 while settling), the six sensor channels, a rig.
std::string RecorderLog(const std::string& rig_lines, double settle_s, double record_s) {
  std::string s = "# float-ident record\n" + rig_lines + "t,step,settling,eta1,eta2,theta1,theta2,delta1,delta2,Fx,Fy,Fz,Tx,Ty,Tz,seq\n";
  const double rate = 1000;
  int seq = 0;
  // Two equal consecutive setpoints, then a third.
  const double eta[3] = {0.5, 0.5, 0.7};
  for (int step = 0; step < 3; ++step) {
    const int n = static_cast<int>((settle_s + record_s) * rate);
    for (int i = 0; i < n; ++i) {
      const double t = step * (settle_s + record_s) + i / rate;
      const bool settling = i < settle_s * rate;
      const double noise = 0.01 * std::sin(12.9898 * seq);  // deterministic, zero-mean-ish
      const double fz = 30 * eta[step] * eta[step] + (settling ? 2 * std::exp(-i / 10.0) : 0) + noise;
      char line[256];
      std::snprintf(line, sizeof line, "%.4f,%d,%d,%.2f,%.2f,0,0,0,0,%.4f,%.4f,%.4f,0.001,0.002,%.4f,%d\n", t, step,
                    settling ? 1 : 0, eta[step], eta[step], 0.1 + noise, 2.0 * step + noise, fz, 0.03 + noise, ++seq);
      s += line;
    }
  }
  return s;
}

TEST(SteadyStream, RecorderStepSettlingAndRigAreUsed) {
  CsvTable raw, st;
  SteadyReport rep;
  std::string err;
  // 0.2 s settling + 0.3 s recording: the fixed 0.5 s settling time would leave nothing.
  ASSERT_TRUE(ParseBenchLog(RecorderLog("# rig: vertical\n", 0.2, 0.3), "rec.csv", &raw, &err)) << err;
  ASSERT_TRUE(ExtractSteady(raw, SteadyOptions{}, &st, &rep, &err)) << err;
  EXPECT_EQ(rep.segments, 3);  // the equal consecutive setpoints stay apart
  EXPECT_EQ(rep.kept, 3) << Describe(rep);
  EXPECT_EQ(rep.rig, "vertical");
  EXPECT_TRUE(st.has("Fz") && st.has("Tz"));
  EXPECT_FALSE(st.has("Fx") || st.has("Fy") || st.has("settling"));
  EXPECT_EQ(st.col("samples")[0], 300.0);  // exactly the unmarked rows
  EXPECT_NEAR(st.col("Fz")[0], 7.5, 0.01);
  EXPECT_EQ(st.comments, std::vector<std::string>{"rig: vertical"});
  // An explicit settling time overrides the column: 0.5 s leaves nothing in a 0.5 s segment.
  SteadyOptions fixed;
  fixed.settle_from_log = false;
  EXPECT_FALSE(ExtractSteady(raw, fixed, &st, &rep, &err));
  EXPECT_NE(err.find("too short"), std::string::npos) << err;

  // Lateral: the channel the recorder names becomes Fx.
  ASSERT_TRUE(ParseBenchLog(RecorderLog("# rig: lateral\n# lateral channel: Fy\n", 0.2, 0.3), "rec.csv", &raw, &err)) << err;
  ASSERT_TRUE(ExtractSteady(raw, SteadyOptions{}, &st, &rep, &err)) << err;
  EXPECT_EQ(st.names[6], "Fx");
  EXPECT_FALSE(st.has("Fz") || st.has("Fy"));
  EXPECT_NEAR(st.col("Fx")[1], 2.0, 0.01);  // step 1 logged Fy = 2 N
  EXPECT_EQ(st.comments, std::vector<std::string>{"rig: lateral"});
}

TEST(CsvReader, CommentsAreKeptAndCompressedFilesReadLikePlainOnes) {
  const std::string text = "\xEF\xBB\xBF# rig: vertical\r\neta1,Fz\r\n0.5,1\r\n # event x\n0.6,2\n";
  CsvTable t;
  std::string err;
  ASSERT_TRUE(ParseCsv(text, "a.csv", BenchColumnSpec, &t, &err)) << err;
  EXPECT_EQ(t.comments, (std::vector<std::string>{"rig: vertical", "event x"}));
  EXPECT_EQ(t.line_of_row, (std::vector<int>{3, 5}));
  test::TempDir d;
  for (int k = 0; k < 3; ++k) {
    const std::string path = d.file("a" + std::to_string(k));
    if (k == 0) test::WriteFile(path, text);
    if (k == 1) WriteGz(path, text);
    if (k == 2) WriteZst(path, text);
    CsvTable f;
    ASSERT_TRUE(ReadCsvFile(path, BenchColumnSpec, &f, &err)) << err;
    EXPECT_EQ(FormatCsv(f, f.comments), FormatCsv(t, t.comments)) << k;
    EXPECT_EQ(f.line_of_row, t.line_of_row);
  }
  // A line longer than the reader's buffer grows it.
  std::string wide = "eta1";
  for (int c = 0; c < 300; ++c) wide += ",Fz" + std::to_string(c);
  wide += ",Fz\n0.5";
  for (int c = 0; c < 301; ++c) wide += ",1.25";
  wide += "\n";
  CsvReader r(MemoryByteSource(wide), "w.csv", 64);
  ASSERT_TRUE(r.ReadHeader(BenchColumnSpec, &err)) << err;
  CsvRowBlock b;
  ASSERT_TRUE(r.ReadBlock(10, &b, &err)) << err;
  ASSERT_EQ(b.rows(), 1u);
  EXPECT_EQ(b.row(0)[301], 1.25);
}

}  // namespace
}  // namespace flt

namespace flt {
namespace {

std::string ProgressText(bool tty) {
  FILE* f = std::tmpfile();
  Progress p(f, tty, 3600.0);
  for (int i = 0; i < 50; ++i)
    if (p.due()) p.Show("rows " + std::to_string(i));
  p.Event("event x");
  p.Finish();
  std::rewind(f);
  std::string s;
  char buf[256];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
  std::fclose(f);
  return s;
}

TEST(Progress, APipeGetsRareFullLinesATerminalARedraw) {
  // A pipe: the first update, then nothing for the period; whole lines, no carriage return.
  EXPECT_EQ(ProgressText(false), "rows 0\nevent x\n");
  // A terminal: redrawn in place (at most 5 per second, so 50 quick calls draw once).
  const std::string tty = ProgressText(true);
  EXPECT_NE(tty.find("\rrows 0"), std::string::npos) << tty;
  EXPECT_EQ(tty.find("rows 1"), std::string::npos) << tty;
  EXPECT_NE(tty.find("event x\n"), std::string::npos) << tty;
}

}  // namespace
}  // namespace flt
