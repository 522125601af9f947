#pragma once
// Gnuplot as the plotting engine of the reports: figure scripts in, SVG documents out.
//
// All figures of a report are rendered by ONE gnuplot process (startup dominates otherwise).
// Safety: gnuplot is executed directly (fork + execv, no shell) inside a fresh private temp
// folder; the script and the SVG files have fixed names chosen here, so no user-supplied file
// name ever reaches gnuplot or a shell. User text (column names, titles) enters the scripts
// only through GpQuote, which makes it an inert single-quoted string; data enters only as
// numbers in inline datablocks (AppendDatablock).
// A missing gnuplot is an error that names the Debian package (gnuplot-nox).
#include <string>
#include <string_view>
#include <vector>

namespace flt::report {

struct GnuplotOptions {
  std::string executable = "gnuplot";  // a name searched on PATH, or a path containing '/'
  double timeout_s = 120;              // the whole batch; the process is killed after that
  std::string font = "DejaVu Sans,11";
};

struct GnuplotFigure {
  int width_px = 640, height_px = 420;  // SVG viewBox; the page scales it (dynamic size)
  std::string script;                   // commands that plot into the current output
};

// Resolves the executable to a path. Error: "... install the Debian package gnuplot-nox".
bool FindGnuplot(const std::string& executable, std::string* path, std::string* error);

// Version string of the engine ("gnuplot 5.4 patchlevel 4"), or "" when it cannot be run.
std::string GnuplotVersion(const GnuplotOptions& opt);

// Renders every figure (in order) to an SVG document. On failure returns false with gnuplot's
// message (its own line numbers refer to the generated script, which is then quoted).
bool RenderSvgs(const std::vector<GnuplotFigure>& figures, const GnuplotOptions& opt, std::vector<std::string>* svgs,
                std::string* error);

// `text` as a gnuplot single-quoted string literal: quotes doubled, control characters and
// backquotes replaced, so it can neither end the string nor the command.
std::string GpQuote(std::string_view text);

// Appends "$name << EOD" with one row per index of the (equal-length) columns; NaN and
// infinities are written as NaN (gnuplot skips them). `name` must be [A-Za-z0-9_]+.
void AppendDatablock(std::string* script, const std::string& name, const std::vector<const std::vector<double>*>& cols);

}  // namespace flt::report
