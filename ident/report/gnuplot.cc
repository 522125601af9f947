#include "ident/report/gnuplot.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <thread>

#include "runtime/io/atomic_file.h"
#include "runtime/io/csv_table.h"

namespace flt::report {

namespace {

const char* kMissing =
    "the plotting engine gnuplot was not found; install the Debian package gnuplot-nox "
    "(apt-get install gnuplot-nox, or ./scripts/setup.sh)";

bool IsExecutable(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(p.c_str(), X_OK) == 0;
}

// A private folder that removes itself.
struct ScratchDir {
  std::string path;
  ScratchDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "float-report-XXXXXX").string();
    if (char* p = ::mkdtemp(tmpl.data())) path = p;
  }
  ~ScratchDir() {
    std::error_code ec;
    if (!path.empty()) std::filesystem::remove_all(path, ec);
  }
};

// Runs `exe args...` with the working directory `dir`, stdout and stderr to files in it.
// Returns the exit status, -1 when it could not start, -2 on timeout (then killed).
int RunIn(const std::string& exe, const std::vector<std::string>& args, const std::string& dir, double timeout_s) {
  // Everything the child needs is prepared before fork (the child only makes system calls).
  std::vector<std::string> argv_s = {exe};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    if (::chdir(dir.c_str()) != 0) ::_exit(126);
    const int in = ::open("/dev/null", O_RDONLY);
    const int out = ::open("stdout.txt", O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const int err = ::open("stderr.txt", O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (in < 0 || out < 0 || err < 0) ::_exit(126);
    ::dup2(in, 0);
    ::dup2(out, 1);
    ::dup2(err, 2);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int st = 0;
  for (;;) {
    const pid_t r = ::waitpid(pid, &st, WNOHANG);
    if (r == pid) break;
    if (r < 0 && errno != EINTR) return -1;
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &st, 0);
      return -2;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::string ReadOrEmpty(const std::string& p) {
  std::string s, e;
  ReadWholeFile(p, &s, &e);
  return s;
}

std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ' || s.back() == '\r')) s.pop_back();
  return s;
}

}  // namespace

bool FindGnuplot(const std::string& executable, std::string* path, std::string* error) {
  if (executable.find('/') != std::string::npos) {
    if (IsExecutable(executable)) {
      *path = executable;
      return true;
    }
    *error = executable + ": not an executable file; " + kMissing;
    return false;
  }
  const char* env = std::getenv("PATH");
  std::string dirs = env ? env : "/usr/local/bin:/usr/bin:/bin";
  size_t start = 0;
  while (start <= dirs.size()) {
    size_t end = dirs.find(':', start);
    if (end == std::string::npos) end = dirs.size();
    std::string d = dirs.substr(start, end - start);
    if (d.empty()) d = ".";
    const std::string p = d + "/" + executable;
    if (IsExecutable(p)) {
      *path = p;
      return true;
    }
    start = end + 1;
  }
  *error = kMissing;
  return false;
}

std::string GnuplotVersion(const GnuplotOptions& opt) {
  std::string exe, err;
  if (!FindGnuplot(opt.executable, &exe, &err)) return "";
  ScratchDir dir;
  if (dir.path.empty() || RunIn(exe, {"--version"}, dir.path, 10) != 0) return "";
  return Trim(ReadOrEmpty(dir.path + "/stdout.txt"));
}

bool RenderSvgs(const std::vector<GnuplotFigure>& figures, const GnuplotOptions& opt, std::vector<std::string>* svgs,
                std::string* error) {
  svgs->clear();
  std::string exe;
  if (!FindGnuplot(opt.executable, &exe, error)) return false;
  if (figures.empty()) return true;
  ScratchDir dir;
  if (dir.path.empty()) {
    *error = std::string("cannot create a temporary folder for gnuplot: ") + std::strerror(errno);
    return false;
  }
  std::string script;
  char name[32];
  for (size_t i = 0; i < figures.size(); ++i) {
    const auto& f = figures[i];
    std::snprintf(name, sizeof name, "fig%04zu.svg", i);
    script += "reset\n";
    script += "set terminal svg size " + std::to_string(f.width_px) + "," + std::to_string(f.height_px) +
              " dynamic noenhanced font " + GpQuote(opt.font) + " background '#ffffff'\n";
    script += std::string("set output '") + name + "'\n";
    script += "set encoding utf8\n";
    script += f.script;
    if (!script.empty() && script.back() != '\n') script += '\n';
    script += "unset output\n";
  }
  if (!WriteFileAtomically(dir.path + "/figures.gp", script, error)) return false;
  const int rc = RunIn(exe, {"figures.gp"}, dir.path, opt.timeout_s);
  if (rc != 0) {
    const std::string err = Trim(ReadOrEmpty(dir.path + "/stderr.txt"));
    if (rc == -2)
      *error = "gnuplot did not finish within " + std::to_string(int(opt.timeout_s)) + " s (killed)";
    else if (rc == 127 || rc == -1)
      *error = exe + ": cannot be started; " + kMissing;
    else
      *error = "gnuplot failed (exit status " + std::to_string(rc) +
               ") on the generated figure script: " + (err.size() > 2000 ? err.substr(err.size() - 2000) : err);
    return false;
  }
  for (size_t i = 0; i < figures.size(); ++i) {
    std::snprintf(name, sizeof name, "fig%04zu.svg", i);
    std::string svg;
    if (!ReadWholeFile(dir.path + "/" + name, &svg, error) || svg.find("<svg") == std::string::npos) {
      *error = "gnuplot produced no SVG for figure " + std::to_string(i + 1) + ": " +
               Trim(ReadOrEmpty(dir.path + "/stderr.txt"));
      return false;
    }
    svgs->push_back(std::move(svg));
  }
  return true;
}

std::string GpQuote(std::string_view text) {
  std::string s = "'";
  for (char c : text) {
    if (c == '\'')
      s += "''";
    else if (c == '`')
      s += "''";  // no command substitution, even should quoting rules change
    else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      s += ' ';
    else
      s += c;
  }
  s += "'";
  return s;
}

void AppendDatablock(std::string* script, const std::string& name,
                     const std::vector<const std::vector<double>*>& cols) {
  *script += "$" + name + " << EOD\n";
  const size_t n = cols.empty() ? 0 : cols[0]->size();
  for (size_t r = 0; r < n; ++r) {
    for (size_t c = 0; c < cols.size(); ++c) {
      if (c) *script += ' ';
      const double v = r < cols[c]->size() ? (*cols[c])[r] : NAN;
      if (std::isfinite(v))
        AppendNumber(script, v);
      else
        *script += "NaN";
    }
    *script += '\n';
  }
  *script += "EOD\n";
}

}  // namespace flt::report
