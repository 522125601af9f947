#pragma once
// Plot descriptions turned into gnuplot scripts (ident/report/gnuplot.h): x-y series as points,
// lines, boxes or a filled band, single plots and grids of small panels (multiplot).
// A series without any finite point is left out; a plot left with nothing shows "no data"
// (gnuplot would otherwise abort the whole batch).
#include <limits>
#include <string>
#include <vector>

#include "ident/report/gnuplot.h"

namespace flt::report {

// The reports' colours: measured / first series blue, model or "after" red, then green,
// orange (trends), purple, grey; kInk and kGrey for reference lines.
inline constexpr const char* kBlue = "#1f5fa8";
inline constexpr const char* kRed = "#d1495b";
inline constexpr const char* kGreen = "#2e8540";
inline constexpr const char* kOrange = "#e07b00";
inline constexpr const char* kInk = "#1b1f24";
inline constexpr const char* kGrey = "#57606a";
inline constexpr const char* kPurple = "#6f42c1";
inline constexpr const char* kPalette[6] = {kBlue, kRed, kGreen, kOrange, kPurple, kGrey};

struct Series {
  enum Kind { kPoints, kLines, kLinesPoints, kSteps, kBoxes, kBand };
  std::string title;  // "" = not in the key
  Kind kind = kPoints;
  std::vector<double> x, y;
  std::vector<double> y2;  // kBand: the band is between y and y2
  std::string color = "#1f5fa8";
  double width = 1.5;  // line width, or point size for kPoints
  int dash = 0;        // 0 solid, else gnuplot dash type
};

struct Plot {
  std::string title, xlabel, ylabel;
  std::vector<Series> series;
  double xmin = std::numeric_limits<double>::quiet_NaN(), xmax = std::numeric_limits<double>::quiet_NaN();
  double ymin = std::numeric_limits<double>::quiet_NaN(), ymax = std::numeric_limits<double>::quiet_NaN();
  std::string key = "top left";      // gnuplot key position, "" = no key
  bool square = false;               // equal scales (size ratio -1)
  bool zero_line = false;            // a thin horizontal line at y = 0
  std::vector<std::string> labels;   // text shown at the top right inside the plot, one per line
  bool labels_left = false;          // ... or at the top left
  int max_xtics = 7, max_ytics = 7;  // about this many tick marks (nice steps)
  // Smallest y range shown (around the data's middle) so that a flat signal is drawn flat
  // instead of magnifying rounding noise; 0 = only a relative floor of 1e-9.
  double min_yspan = 0;
};

GnuplotFigure SinglePlot(const Plot& p, int width_px, int height_px);
// `cols` panels per row; each row `row_px` high.
GnuplotFigure PanelGrid(const std::vector<Plot>& panels, int cols, int width_px, int row_px, const std::string& title);

// Means of y in `bins` bins of equal count along x (sorted), as (x mean, y mean) points: the
// trend line drawn over a residual scatter.
void BinnedMeans(const std::vector<double>& x, const std::vector<double>& y, int bins, std::vector<double>* bx,
                 std::vector<double>* by);

}  // namespace flt::report
