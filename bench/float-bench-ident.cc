// float-bench-ident: how fast float-ident reads bench logs and how much memory it needs.
//  1. raw logs of 1 M and 4 M rows (1 kHz, one second per setpoint, 10 columns, the sensor's
//     resolution: the layout) written to --dir; for each, in a fresh child process
//     (so peak memories do not mix; the peak is the child's ru_maxrss from wait4):
//       steady, streaming (the 'steady' command: parse + extraction + atomic write), MB/s;
//       steady, in memory (the whole table read first, as before the streaming reader);
//  2. the whole job raw -> steady -> fit (+ prune, 5-fold CV) on the 1 M-row log, against a
//     pandas + statsmodels script doing read, steady means, fit and backward elimination
//     (bench/pandas_steady_fit.py, run with /usr/bin/python3 when pandas and statsmodels
//     import; skipped, and said so, when they do not);
//  3. the paper's case (600 vertical-rig samples + the lateral rig): fit time, mean of repeats.
#include <spawn.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <thread>

#include "ident/identify.h"
#include "ident/io/bench_log.h"
#include "ident/steady.h"
#include "runtime/io/atomic_file.h"
#include "sim/aero/float_aero.h"
#include "sim/bench/bench_simulator.h"

extern char** environ;

using namespace flt;
using Clock = std::chrono::steady_clock;

static double Seconds(Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); }

// A vertical-rig raw log: random grid setpoints, first-order settling (30 ms), noise, values at
// the resolution a Net F/T reports (1/1000 N, 1/100000 N*m), written row by row.
static bool WriteRawLog(const std::string& path, int setpoints, std::string* error) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) {
    *error = "cannot write " + path;
    return false;
  }
  std::fprintf(f, "# raw bench log, simulated by float-bench-ident\n# rig: vertical\n"
                  "t,eta1,eta2,theta1,theta2,delta1,delta2,Fx,Fz,Tz\n");
  const FloatAero aero;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01(0, 1);
  const double eta[3] = {0.4, 0.5, 0.6}, defl[5] = {-45, -20, 0, 20, 45};
  double w_prev[6] = {0, 0, 0, 0, 0, 0};
  const int rate = 1000;
  for (int k = 0; k < setpoints; ++k) {
    double u[6] = {eta[rng() % 3], eta[rng() % 3], defl[rng() % 5], defl[rng() % 5], defl[rng() % 5], defl[rng() % 5]};
    double w[6];
    aero.Wrench(u, w);
    for (int i = 0; i < rate; ++i) {
      const double t = k + static_cast<double>(i) / rate;
      const double a = std::exp(-static_cast<double>(i) / rate / 0.03);
      auto val = [&](int c, double noise) { return w[c] + (w_prev[c] - w[c]) * a + noise * n01(rng); };
      std::fprintf(f, "%.3f,%g,%g,%g,%g,%g,%g,%.3f,%.3f,%.5f\n", t, u[0], u[1], u[2], u[3], u[4], u[5], val(0, 0.05),
                   val(2, 0.05), val(5, 0.002));
    }
    std::copy(w, w + 6, w_prev);
  }
  if (std::fclose(f) != 0) {
    *error = "cannot write " + path;
    return false;
  }
  return true;
}

static int Fail(const std::string& e) {
  std::fprintf(stderr, "float-bench-ident: %s\n", e.c_str());
  return 1;
}

// The child jobs: steady (streaming), steady-memory (table first), job (steady + fit).
static int RunChild(const std::string& what, const std::string& in, const std::string& out) {
  std::string err;
  CsvTable steady;
  SteadyReport rep;
  const auto t0 = Clock::now();
  if (what == "steady-memory") {
    CsvTable raw;
    if (!ReadBenchLog(in, &raw, &err) || !ExtractSteady(raw, SteadyOptions{}, &steady, &rep, &err)) return Fail(err);
  } else if (!ExtractSteadyFromFile(in, SteadyOptions{}, 2, nullptr, &steady, &rep, &err)) {
    return Fail(err);
  }
  if (!WriteFileAtomically(out, FormatCsv(steady, steady.comments), &err)) return Fail(err);
  const double t_steady = Seconds(t0);
  double t_fit = 0;
  if (what == "job") {
    CsvTable back;
    IdentifyResult res;
    const auto t1 = Clock::now();
    if (!ReadBenchLog(out, &back, &err) || !Identify(back, "", IdentifyOptions{}, &res, &err)) return Fail(err);
    t_fit = Seconds(t1);
    std::printf("  fit: %zu components, Fz R2 %.4f, %zu of %d terms kept\n", res.model.components.size(),
                res.model.components["Fz"].r2, res.model.components["Fz"].terms.size(), res.model.components["Fz"].basis_size);
  }
  std::printf("%.6f %.6f %llu %d %d\n", t_steady, t_fit, static_cast<unsigned long long>(rep.rows), rep.segments, rep.kept);
  return 0;
}

struct ChildResult {
  bool ok = false;
  double wall_s = 0, cpu_s = 0, steady_s = 0, fit_s = 0, peak_mb = 0;
  std::string out;
};

// Runs argv with stdout captured; peak memory from wait4's ru_maxrss.
static ChildResult Spawn(const std::vector<std::string>& args) {
  ChildResult r;
  int pipefd[2];
  if (pipe(pipefd) != 0) return r;
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, pipefd[1], 1);
  posix_spawn_file_actions_addclose(&fa, pipefd[0]);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid;
  const auto t0 = Clock::now();
  const int sp = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  close(pipefd[1]);
  if (sp != 0) {
    close(pipefd[0]);
    return r;
  }
  char buf[4096];
  ssize_t n;
  while ((n = read(pipefd[0], buf, sizeof buf)) > 0) r.out.append(buf, static_cast<size_t>(n));
  close(pipefd[0]);
  int status = 0;
  struct rusage ru {};
  wait4(pid, &status, 0, &ru);
  r.wall_s = Seconds(t0);
  r.peak_mb = ru.ru_maxrss / 1024.0;
  r.cpu_s = ru.ru_utime.tv_sec + ru.ru_stime.tv_sec + 1e-6 * (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
  r.ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  const auto last = r.out.rfind('\n', r.out.size() > 1 ? r.out.size() - 2 : 0);
  std::sscanf(r.out.c_str() + (last == std::string::npos ? 0 : last + 1), "%lf %lf", &r.steady_s, &r.fit_s);
  return r;
}

static double FileMb(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 ? st.st_size / 1e6 : 0;
}

int main(int argc, char** argv) {
  CLI::App app{"float-bench-ident: bench-log read throughput, peak memory and fit time (prints its figures)"};
  int repeats = 20;
  std::string dir = "/tmp", child, child_in, child_out, python = "/usr/bin/python3";
  bool keep = false;
  app.add_option("--repeats", repeats, "repeats of the 600-sample fit")->capture_default_str();
  app.add_option("--dir", dir, "where the raw logs are written (about 330 MB)")->capture_default_str();
  app.add_option("--python", python, "Python with pandas and statsmodels for the comparison")->capture_default_str();
  app.add_flag("--keep", keep, "keep the raw logs");
  app.add_option("--child", child, "internal: run one measured job in this process")->group("");
  app.add_option("--in", child_in, "internal")->group("");
  app.add_option("--out", child_out, "internal")->group("");
  CLI11_PARSE(app, argc, argv);
  if (!child.empty()) return RunChild(child, child_in, child_out);

  const std::string self = "/proc/self/exe";
  char exe[4096];
  const ssize_t len = readlink(self.c_str(), exe, sizeof exe - 1);
  if (len <= 0) return Fail("cannot find this executable");
  exe[len] = 0;
  std::string err;
  struct Size {
    int setpoints;
    std::string path;
    double mb = 0;
    ChildResult stream, memory;
  };
  std::vector<Size> sizes(2);
  sizes[0].setpoints = 1000;
  sizes[0].path = dir + "/float-bench-raw-1M.csv";
  sizes[1].setpoints = 4000;
  sizes[1].path = dir + "/float-bench-raw-4M.csv";
  for (auto& s : sizes) {
    std::printf("writing %s (%d setpoints x 1000 rows) ...\n", s.path.c_str(), s.setpoints);
    std::fflush(stdout);
    if (!WriteRawLog(s.path, s.setpoints, &err)) return Fail(err);
    s.mb = FileMb(s.path);
  }
  const std::string steady_out = dir + "/float-bench-steady.csv";
  // The machine may be shared: the load and the CPU seconds say how much of it the run had.
  double load = 0;
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf", &load) != 1) load = 0;
    std::fclose(f);
  }
  std::printf("\nsteady (parse + extraction + write), one child process per run, peak = child's max RSS;\n"
              "load average %.1f on %u cores (CPU s: user + sys of the child)\n", load, std::thread::hardware_concurrency());
  std::printf("%-4s %6s | %-40s | %-40s\n", "rows", "MB", "streaming: wall s, MB/s, CPU s, peak MB", "in memory: wall s, MB/s, CPU s, peak MB");
  for (auto& s : sizes) {
    s.stream = Spawn({exe, "--child", "steady", "--in", s.path, "--out", steady_out});
    s.memory = Spawn({exe, "--child", "steady-memory", "--in", s.path, "--out", steady_out});
    if (!s.stream.ok || !s.memory.ok) return Fail("a child failed:\n" + s.stream.out + s.memory.out);
    std::printf("%-4s %6.0f | %6.2f s %5.0f MB/s %6.2f s %7.1f MB | %6.2f s %5.0f MB/s %6.2f s %7.1f MB\n",
                s.setpoints == 1000 ? "1 M" : "4 M", s.mb, s.stream.wall_s, s.mb / s.stream.wall_s, s.stream.cpu_s,
                s.stream.peak_mb, s.memory.wall_s, s.mb / s.memory.wall_s, s.memory.cpu_s, s.memory.peak_mb);
  }
  std::printf("streaming peak, 4 M / 1 M rows: %.2fx (target <= 1.5x, and < 128 MB: %.1f MB)\n",
              sizes[1].stream.peak_mb / sizes[0].stream.peak_mb, sizes[1].stream.peak_mb);
  std::printf("streaming throughput at 4 M rows: %.0f MB/s wall, %.0f MB per CPU second (target >= 300 MB/s)\n",
              sizes[1].mb / sizes[1].stream.wall_s, sizes[1].mb / sizes[1].stream.cpu_s);

  std::printf("\nwhole job raw -> steady -> fit (prune, 5-fold CV), 1 M rows:\n");
  ChildResult job = Spawn({exe, "--child", "job", "--in", sizes[0].path, "--out", steady_out});
  if (!job.ok) return Fail("the job failed:\n" + job.out);
  std::printf("float-ident: %.2f s wall, %.2f CPU s (steady %.2f s, fit %.3f s), peak %.1f MB\n%s", job.wall_s, job.cpu_s,
              job.steady_s, job.fit_s, job.peak_mb, job.out.substr(0, job.out.rfind('\n', job.out.size() - 2) + 1).c_str());
  const std::string script = std::string(FLOAT_SOURCE_DIR) + "/bench/pandas_steady_fit.py";
  ChildResult probe = Spawn({python, "-c", "import pandas, statsmodels"});
  if (!probe.ok) {
    std::printf("pandas + statsmodels: not importable by %s: comparison skipped (Debian: apt-get install "
                "python3-pandas python3-statsmodels)\n",
                python.c_str());
  } else {
    ChildResult py = Spawn({python, script, sizes[0].path});
    if (!py.ok) {
      std::printf("pandas + statsmodels: the script failed:\n%s", py.out.c_str());
    } else {
      std::printf("%s", py.out.c_str());
      std::printf("pandas + statsmodels: %.2f s wall, %.2f CPU s, peak %.1f MB; float-ident is %.1fx faster in wall time, "
                  "%.1fx in CPU time (target >= 5x)\n",
                  py.wall_s, py.cpu_s, py.peak_mb, py.wall_s / job.wall_s, py.cpu_s / job.cpu_s);
    }
  }
  if (!keep) {
    for (const auto& s : sizes) std::remove(s.path.c_str());
    std::remove(steady_out.c_str());
  }

  IdentifyResult res;
  CsvTable paper = SimulateSteadyBench(FloatAero{}, BenchOptions{});
  auto t0 = Clock::now();
  for (int i = 0; i < repeats; ++i) {
    if (!Identify(paper, "", IdentifyOptions{}, &res, &err)) return Fail(err);
  }
  std::printf("\nfit, paper case (600 vertical + 280 lateral rows, 4 components, pruning and 5-fold CV): %.2f ms mean of %d\n",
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
