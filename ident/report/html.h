#pragma once
// One self-contained HTML page: text, tables and gnuplot figures inlined as SVG. Nothing in
// the page refers to a network or a file (no scripts, fonts or images from elsewhere), so it
// can be mailed to a colleague and printed (print styles keep figures off page breaks).
// Every figure is rendered in one gnuplot batch when the page is finished.
#include <string>
#include <string_view>
#include <vector>

#include "ident/report/gnuplot.h"

namespace flt::report {

std::string Escape(std::string_view text);  // &, <, >, ", ' as entities
// A number for a table: %.*g with `digits` significant digits; "n/a" for NaN/inf.
std::string Num(double v, int digits = 4);
std::string Fixed(double v, int decimals);

// Makes a gnuplot SVG document fit for inlining: drops the XML prolog, prefixes every id (and
// every reference to it) with `id_prefix` so figures cannot capture each other's symbols, and
// gives it an accessible name.
std::string InlineSvg(const std::string& svg, const std::string& id_prefix, const std::string& label);

class HtmlPage {
 public:
  HtmlPage(std::string title, std::string subtitle);

  void Section(const std::string& title, const std::string& anchor);  // h2, listed in the contents
  void Subsection(const std::string& title);                          // h3
  void Paragraph(const std::string& text);                            // escaped
  void Note(const std::string& text);                                 // an aside (warnings, caveats)
  void Raw(const std::string& html);                                  // trusted markup
  // A table; cells are escaped text. Columns listed in `numeric` are right-aligned.
  void Table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
             const std::vector<int>& numeric = {}, const std::string& css_class = "");
  // Figures between BeginGrid/EndGrid are laid out side by side (wide: `min_px` per column).
  void BeginGrid(int min_px = 380);
  void EndGrid();
  void Figure(GnuplotFigure fig, const std::string& caption);

  int num_figures() const { return static_cast<int>(figures_.size()); }
  bool Render(const GnuplotOptions& opt, std::string* html, std::string* error) const;

 private:
  std::string title_, subtitle_;
  std::string body_;
  std::vector<std::pair<std::string, std::string>> toc_;  // title, anchor
  std::vector<GnuplotFigure> figures_;
  std::vector<std::string> captions_;
};

}  // namespace flt::report
