// float-bench-ident: read throughput and fit time of float-ident.
//  1. a 1,000,000-row raw bench log (simulated, ~120 MB of CSV): parse throughput (MB/s)
//     against a baseline istringstream parser in the same run; steady-state extraction time;
//     fit time on the raw rows directly and on the extracted steady samples;
//  2. the paper's case (600 vertical-rig samples + the lateral rig): fit time, mean of repeats.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <sstream>

#include "ident/identify.h"
#include "ident/io/bench_log.h"
#include "ident/steady.h"
#include "sim/bench/bench_simulator.h"

using namespace flt;
using Clock = std::chrono::steady_clock;

static double Seconds(Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); }

// The baseline a reader without a real float parser would use: streams, one cell at a time.
static size_t StreamParse(const std::string& text, double* checksum) {
  std::istringstream in(text);
  std::string line, cell;
  size_t rows = 0;
  double sum = 0;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) {
      if (cell.empty()) continue;
      std::istringstream cs(cell);
      double v = 0;
      cs >> v;
      sum += v;
    }
    ++rows;
  }
  *checksum = sum;
  return rows;
}

int main(int argc, char** argv) {
  CLI::App app{"float-bench-ident: read throughput and fit time (prints its figures)"};
  int repeats = 20;
  app.add_option("--repeats", repeats, "repeats of the 600-sample fit")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  BenchOptions big;
  big.vertical_samples = 1000;
  big.lateral_settings = 36;
  big.rate_hz = 500;
  big.record_s = 1.0;
  big.settle_s = 0.6;
  std::printf("generating the raw log ...\n");
  CsvTable raw = SimulateRawBench(FloatAero{}, big);
  const std::string text = FormatCsv(raw);
  const double mb = text.size() / 1e6;
  std::printf("raw log: %zu rows, %.1f MB\n", raw.rows(), mb);

  auto t0 = Clock::now();
  CsvTable parsed;
  std::string err;
  if (!ParseBenchLog(text, "raw.csv", &parsed, &err)) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  const double t_parse = Seconds(t0);
  t0 = Clock::now();
  double checksum = 0;
  const size_t rows = StreamParse(text, &checksum);
  const double t_stream = Seconds(t0);
  std::printf("read (float-ident, from_chars): %.2f s, %.0f MB/s, %.2f M rows/s\n", t_parse, mb / t_parse,
              parsed.rows() / t_parse / 1e6);
  std::printf("read (baseline, istringstream): %.2f s, %.0f MB/s (%zu rows)\n", t_stream, mb / t_stream, rows);
  std::printf("ratio: float-ident reads %.1fx faster than the stream baseline\n", t_stream / t_parse);

  t0 = Clock::now();
  CsvTable steady;
  SteadyReport rep;
  if (!ExtractSteady(parsed, SteadyOptions{}, &steady, &rep, &err)) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  std::printf("steady extraction: %.3f s (%d setpoints, %d kept)\n", Seconds(t0), rep.segments, rep.kept);

  IdentifyResult res;
  t0 = Clock::now();
  if (!Identify(parsed, "", IdentifyOptions{}, &res, &err)) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  std::printf("fit on the 1,000,000 raw rows directly: %.3f s (Fz n=%d)\n", Seconds(t0), res.model.components["Fz"].n);
  t0 = Clock::now();
  if (!Identify(steady, "", IdentifyOptions{}, &res, &err)) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  std::printf("fit on the %zu steady samples: %.4f s\n", steady.rows(), Seconds(t0));

  CsvTable paper = SimulateSteadyBench(FloatAero{}, BenchOptions{});
  t0 = Clock::now();
  for (int i = 0; i < repeats; ++i) {
    if (!Identify(paper, "", IdentifyOptions{}, &res, &err)) {
      std::fprintf(stderr, "%s\n", err.c_str());
      return 1;
    }
  }
  std::printf("fit, paper case (600 vertical + 280 lateral rows, 4 components, pruning and 5-fold CV): %.2f ms mean of %d\n",
              1e3 * Seconds(t0) / repeats, repeats);
  FitSettings robust;
  robust.robust = true;
  IdentifyOptions ro;
  ro.fit = robust;
  t0 = Clock::now();
  for (int i = 0; i < repeats; ++i) Identify(paper, "", ro, &res, &err);
  std::printf("fit, paper case with --robust (Huber): %.2f ms mean of %d\n", 1e3 * Seconds(t0) / repeats, repeats);
  return 0;
}
