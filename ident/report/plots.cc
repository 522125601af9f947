#include "ident/report/plots.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "runtime/io/csv_table.h"

namespace flt::report {

namespace {

bool HasFinite(const Series& s) {
  for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
    if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) return true;
  return false;
}

std::string Range(double lo, double hi) {
  // "*" autoscales; an empty bound would keep the previous panel's limit in a multiplot.
  std::string s = "[";
  if (std::isfinite(lo))
    AppendNumber(&s, lo);
  else
    s += "*";
  s += ":";
  if (std::isfinite(hi))
    AppendNumber(&s, hi);
  else
    s += "*";
  return s + "]";
}

// Datablocks of a plot (must precede "set multiplot").
std::string Blocks(const Plot& p, const std::string& prefix) {
  std::string s;
  for (size_t i = 0; i < p.series.size(); ++i) {
    const Series& se = p.series[i];
    if (!HasFinite(se)) continue;
    std::vector<const std::vector<double>*> cols = {&se.x, &se.y};
    if (se.kind == Series::kBand) cols.push_back(&se.y2);
    AppendDatablock(&s, prefix + "_" + std::to_string(i), cols);
  }
  return s;
}

// A tick step of 1, 2 or 5 times a power of ten giving about `target` ticks over [lo, hi].
double NiceStep(double lo, double hi, int target) {
  const double raw = (hi - lo) / std::max(1, target);
  if (!(raw > 0) || !std::isfinite(raw)) return 0;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

std::string Tics(const char* axis, const Plot& p, bool x) {
  double lo = x ? p.xmin : p.ymin, hi = x ? p.xmax : p.ymax;
  if (!std::isfinite(lo) || !std::isfinite(hi)) {
    double dlo = INFINITY, dhi = -INFINITY;
    for (const auto& se : p.series)
      for (size_t i = 0; i < se.x.size() && i < se.y.size(); ++i) {
        const double v = x ? se.x[i] : se.y[i];
        if (!std::isfinite(v) || !std::isfinite(x ? se.y[i] : se.x[i])) continue;
        dlo = std::min(dlo, v);
        dhi = std::max(dhi, v);
      }
    if (!std::isfinite(lo)) lo = dlo;
    if (!std::isfinite(hi)) hi = dhi;
  }
  const double step = NiceStep(lo, hi, x ? p.max_xtics : p.max_ytics);
  if (step <= 0) return std::string("set ") + axis + "tics autofreq\n";
  std::string s = std::string("set ") + axis + "tics ";
  AppendNumber(&s, step);
  return s + "\n";
}

// The y range of the data (finite points only).
void YSpan(const Plot& p, double* lo, double* hi) {
  *lo = INFINITY;
  *hi = -INFINITY;
  for (const auto& se : p.series)
    for (size_t i = 0; i < se.x.size() && i < se.y.size(); ++i)
      if (std::isfinite(se.x[i]) && std::isfinite(se.y[i])) {
        *lo = std::min(*lo, se.y[i]);
        *hi = std::max(*hi, se.y[i]);
        if (se.kind == Series::kBand && i < se.y2.size() && std::isfinite(se.y2[i])) {
          *lo = std::min(*lo, se.y2[i]);
          *hi = std::max(*hi, se.y2[i]);
        }
      }
}

std::string Commands(const Plot& in, const std::string& prefix) {
  Plot p = in;
  if (!std::isfinite(p.ymin) && !std::isfinite(p.ymax)) {
    double lo, hi;
    YSpan(p, &lo, &hi);
    if (std::isfinite(lo)) {
      const double span = std::max(p.min_yspan, 1e-9 * (std::abs(lo) + std::abs(hi) + 1e-30));
      if (hi - lo < span) {
        const double mid = 0.5 * (lo + hi);
        p.ymin = mid - 0.5 * span;
        p.ymax = mid + 0.5 * span;
      }
    }
  }
  std::string s;
  s += "set title " + GpQuote(p.title) + " font ',13'\n";
  s += Tics("x", p, true) + Tics("y", p, false);
  s += "set xlabel " + GpQuote(p.xlabel) + "\n";
  s += "set ylabel " + GpQuote(p.ylabel) + "\n";
  s += "set xrange " + Range(p.xmin, p.xmax) + "\nset yrange " + Range(p.ymin, p.ymax) + "\n";
  s += p.key.empty() ? "unset key\n" : "set key " + p.key + " opaque box lc rgb '#d0d7de' samplen 2 spacing 1.1\n";
  s += p.square ? "set size ratio -1\n" : "set size noratio\n";
  s += "set grid lc rgb '#e6e9ed' lw 1\nset border lc rgb '#57606a'\nunset label\n";
  for (size_t i = 0; i < p.labels.size(); ++i)
    s += "set label " + GpQuote(p.labels[i]) + (p.labels_left ? " at graph 0.03, graph " : " at graph 0.98, graph ") +
         std::to_string(0.94 - 0.075 * double(i)) + (p.labels_left ? " left front\n" : " right front\n");
  std::vector<std::string> parts;
  for (size_t i = 0; i < p.series.size(); ++i) {
    const Series& se = p.series[i];
    if (!HasFinite(se)) continue;
    std::string part = "$" + prefix + "_" + std::to_string(i);
    const std::string lc = " lc rgb " + GpQuote(se.color);
    char lw[32];
    std::snprintf(lw, sizeof lw, "%.3g", se.width);
    switch (se.kind) {
      case Series::kPoints:
        part += " using 1:2 with points pt 7 ps " + std::string(lw) + lc;
        break;
      case Series::kLines:
        part += " using 1:2 with lines lw " + std::string(lw) + lc;
        break;
      case Series::kLinesPoints:
        part += " using 1:2 with linespoints pt 7 ps 0.5 lw " + std::string(lw) + lc;
        break;
      case Series::kSteps:
        part += " using 1:2 with steps lw " + std::string(lw) + lc;
        break;
      case Series::kBoxes:
        part += " using 1:2 with boxes fs solid 0.55 border lc rgb '#ffffff'" + lc;
        break;
      case Series::kBand:
        part += " using 1:2:3 with filledcurves fs transparent solid 0.25 noborder" + lc;
        break;
    }
    if (se.dash > 0 && se.kind != Series::kPoints) part += " dt " + std::to_string(se.dash);
    part += se.title.empty() ? " notitle" : " title " + GpQuote(se.title);
    parts.push_back(part);
  }
  if (p.zero_line) parts.push_back("0 with lines lw 1 lc rgb '#57606a' dt 2 notitle");
  if (parts.empty() || (parts.size() == 1 && p.zero_line)) {
    s += "set label 'no data' at graph 0.5, graph 0.5 center front\n";
    if (!std::isfinite(p.xmin)) s += "set xrange [0:1]\n";
    s += "set yrange [0:1]\nplot 2 notitle\n";
    return s;
  }
  s += "plot ";
  for (size_t i = 0; i < parts.size(); ++i) s += (i ? ", \\\n     " : "") + parts[i];
  return s + "\n";
}

}  // namespace

GnuplotFigure SinglePlot(const Plot& p, int width_px, int height_px) {
  GnuplotFigure f;
  f.width_px = width_px;
  f.height_px = height_px;
  f.script = Blocks(p, "d") + Commands(p, "d");
  return f;
}

GnuplotFigure PanelGrid(const std::vector<Plot>& panels, int cols, int width_px, int row_px, const std::string& title) {
  GnuplotFigure f;
  cols = std::max(1, cols);
  const int rows = std::max(1, int((panels.size() + size_t(cols) - 1) / size_t(cols)));
  // Panel titles sit above their panels, in the space between the rows: room for them there
  // (else a title is drawn over the x-axis label of the panel above) and above the first row.
  bool titled = false;
  for (const Plot& p : panels) titled |= !p.title.empty();
  const int title_row_px = titled ? 26 : 0;
  f.width_px = width_px;
  f.height_px = rows * row_px + (title.empty() ? 0 : 30) + title_row_px;
  for (size_t i = 0; i < panels.size(); ++i) f.script += Blocks(panels[i], "p" + std::to_string(i));
  // Margins and spacing in pixels (room for tick labels and axis labels), as screen fractions.
  const double W = f.width_px, H = f.height_px, top_px = (title.empty() ? 12 : 40) + title_row_px;
  char lay[256];
  std::snprintf(lay, sizeof lay, " margins %.4f,%.4f,%.4f,%.4f spacing %.4f,%.4f\n", 72 / W, 1 - 14 / W, 48 / H,
                1 - top_px / H, 78 / W, (62 + title_row_px) / H);
  f.script += "set multiplot layout " + std::to_string(rows) + "," + std::to_string(cols) + " rowsfirst";
  if (!title.empty()) f.script += " title " + GpQuote(title) + " font ',13'";
  f.script += lay;
  for (size_t i = 0; i < panels.size(); ++i) f.script += Commands(panels[i], "p" + std::to_string(i));
  f.script += "unset multiplot\n";
  return f;
}

void BinnedMeans(const std::vector<double>& x, const std::vector<double>& y, int bins, std::vector<double>* bx,
                 std::vector<double>* by) {
  bx->clear();
  by->clear();
  std::vector<size_t> idx;
  for (size_t i = 0; i < x.size() && i < y.size(); ++i)
    if (std::isfinite(x[i]) && std::isfinite(y[i])) idx.push_back(i);
  if (idx.size() < 2 || bins < 1) return;
  std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return x[a] < x[b]; });
  const size_t nb = std::min(size_t(bins), idx.size());
  for (size_t b = 0; b < nb; ++b) {
    const size_t i0 = b * idx.size() / nb, i1 = (b + 1) * idx.size() / nb;
    double sx = 0, sy = 0;
    for (size_t i = i0; i < i1; ++i) {
      sx += x[idx[i]];
      sy += y[idx[i]];
    }
    bx->push_back(sx / double(i1 - i0));
    by->push_back(sy / double(i1 - i0));
  }
}

}  // namespace flt::report
