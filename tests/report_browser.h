#pragma once
// Shared by the report tests: renders an HTML report in headless Chromium (one launch) with a
// small probe script injected at the top of <head>; the probe collects errors (script errors,
// console.error calls, failed resource loads, in capture phase) and, at the load event, counts
// the figures and their drawn SVG elements and every resource the page fetched, and prints it
// as one console line that Chromium logs to stderr. The screenshot is kept as an artefact.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/test_util.h"

namespace flt::test {

inline const char* kChromium = "/usr/bin/chromium";

struct BrowserCheck {
  bool ran = false;
  std::string why;       // when !ran
  // {figures, svgs, empty, min_font_px, font_px[] (per figure), overlaps[{figure, a, b}], errors[],
  //  resources, title}
  nlohmann::json probe;
  std::string log;       // Chromium's stderr
};

inline BrowserCheck RenderInChromium(const std::string& html_path, const std::string& png_path, int width, int height) {
  BrowserCheck r;
  TempDir tmp;
  const std::string probe = R"JS(<script>
window.__fltErrors = [];
window.addEventListener('error', function (e) {
  var t = e.target;
  __fltErrors.push(t && t !== window ? 'resource failed: ' + (t.src || t.href || t.tagName) : String(e.message));
}, true);
(function () { var ce = console.error; console.error = function () {
  __fltErrors.push(Array.prototype.join.call(arguments, ' ')); ce.apply(console, arguments); }; })();
window.addEventListener('load', function () {
  var figs = document.querySelectorAll('figure.plot');
  var svgs = 0, empty = [], fonts = [], overlaps = [];
  figs.forEach(function (f, i) {
    var s = f.querySelector('svg');
    if (!s) { empty.push(i + 1); return; }
    svgs++;
    var box = s.getBoundingClientRect();
    var drawn = s.querySelectorAll('g[id*="gnuplot_plot_"] path, g[id*="gnuplot_plot_"] use, ' +
                                   'g[id*="gnuplot_plot_"] polygon, g[id*="gnuplot_plot_"] rect').length;
    if (box.width < 100 || box.height < 60 || drawn === 0) empty.push(i + 1);
    // Readability: the smallest text as rendered (font size times the figure's scale on the
    // page), and pairs of texts drawn over each other (an axis title on a tick label, ...).
    var vb = s.viewBox && s.viewBox.baseVal && s.viewBox.baseVal.width ? s.viewBox.baseVal.width : box.width;
    var scale = box.width / vb, minFont = 1e9, rects = [];
    s.querySelectorAll('text').forEach(function (t) {
      var txt = (t.textContent || '').trim();
      if (!txt) return;
      var r = t.getBoundingClientRect();
      if (r.width < 1 || r.height < 1) return;
      minFont = Math.min(minFont, parseFloat(getComputedStyle(t).fontSize) * scale);
      rects.push({t: txt, l: r.left, r: r.right, top: r.top, b: r.bottom});
    });
    if (minFont < 1e9) fonts.push(Math.round(minFont * 10) / 10);
    for (var a = 0; a < rects.length; a++)
      for (var c = a + 1; c < rects.length; c++) {
        var A = rects[a], B = rects[c];
        var ox = Math.min(A.r, B.r) - Math.max(A.l, B.l), oy = Math.min(A.b, B.b) - Math.max(A.top, B.top);
        if (ox > 2 && oy > 2) overlaps.push({figure: i + 1, a: A.t, b: B.t});
      }
  });
  console.log('FLT_PROBE ' + JSON.stringify({figures: figs.length, svgs: svgs, empty: empty,
      min_font_px: fonts.length ? Math.min.apply(null, fonts) : 0, font_px: fonts, overlaps: overlaps,
      errors: __fltErrors, resources: performance.getEntriesByType('resource').length, title: document.title}));
});
</script>)JS";
  std::string html = ReadFile(html_path);
  const size_t head = html.find("<head>");
  if (head == std::string::npos) {
    r.why = "no <head> in " + html_path;
    return r;
  }
  html.insert(head + 6, probe);
  const std::string page = tmp.file("probe.html");
  WriteFile(page, html);
  // Chromium once rendered the page and then hung before writing the screenshot until the
  // timeout killed it (a CI-like run, 2026-12-18): the browser's hang, not the report's. A second
  // launch with a fresh profile then, said in the log; the checks below are the same.
  for (int attempt = 0; attempt < 2; ++attempt) {
    std::filesystem::remove(png_path);
    const std::string profile = tmp.file("profile" + std::to_string(attempt));
    const std::string cmd = std::string("timeout 90 ") + kChromium +
                            " --headless --no-sandbox --disable-gpu --disable-background-networking"
                            " --disable-component-update --disable-sync --no-first-run --hide-scrollbars"
                            " --enable-logging=stderr --v=0 --user-data-dir='" +
                            profile + "' --window-size=" + std::to_string(width) + "," + std::to_string(height) +
                            " --screenshot='" + png_path + "' 'file://" + page + "' 2>&1";
    FILE* f = popen(cmd.c_str(), "r");
    if (!f) {
      r.why = "cannot start chromium";
      return r;
    }
    r.log.clear();
    char buf[4096];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, f)) > 0) r.log.append(buf, n);
    pclose(f);
    if (std::filesystem::exists(png_path) && r.log.find("FLT_PROBE ") != std::string::npos) break;
    std::fprintf(stderr, "chromium: no screenshot or probe on launch %d (timeout or crash), %s\n", attempt + 1,
                 attempt == 0 ? "launching once more" : "giving up");
  }
  if (!std::filesystem::exists(png_path)) {
    r.why = "chromium wrote no screenshot (timeout or crash, twice); its log:\n" + r.log;
    return r;
  }
  const size_t p = r.log.find("FLT_PROBE ");
  if (p == std::string::npos) {
    r.why = "no probe output from chromium (timeout or crash); its log:\n" + r.log;
    return r;
  }
  const size_t start = p + 10;
  const size_t end = r.log.find("\", source:", start);
  try {
    r.probe = nlohmann::json::parse(r.log.substr(start, end == std::string::npos ? std::string::npos : end - start));
  } catch (const std::exception& e) {
    r.why = std::string("probe output is not JSON: ") + e.what();
    return r;
  }
  r.ran = true;
  return r;
}

// A page as a reader gets it: `figures` figures (or at least min_figures when figures < 0),
// each an SVG with something drawn, no script or load error, nothing fetched (self-contained),
// readable (below), and a screenshot taken.
inline void ExpectReadable(const BrowserCheck& b, double min_font_px = 9.0);
inline void ExpectDrawnSelfContainedReadable(const BrowserCheck& b, const std::string& png, int figures, int min_figures = 1) {
  const int n = b.probe.value("figures", 0);
  if (figures >= 0) {
    EXPECT_EQ(n, figures) << b.probe.dump();
  } else {
    EXPECT_GE(n, min_figures) << b.probe.dump();
  }
  EXPECT_EQ(b.probe.value("svgs", -1), n) << b.probe.dump();
  EXPECT_TRUE(b.probe["empty"].empty()) << "figures without drawn data: " << b.probe["empty"].dump();
  EXPECT_TRUE(b.probe["errors"].empty()) << b.probe["errors"].dump();
  EXPECT_EQ(b.probe.value("resources", -1), 0) << "the page fetched something: it must be self-contained";
  ExpectReadable(b);
  EXPECT_GT(std::filesystem::file_size(png), 20000u) << "screenshot " << png;
}

// What a reader needs of every figure at the test's window width: text at least min_font_px
// high as rendered (a figure shrunk to a thumbnail fails) and no text drawn over another.
inline void ExpectReadable(const BrowserCheck& b, double min_font_px) {
  EXPECT_GE(b.probe.value("min_font_px", 0.0), min_font_px)
      << "smallest text as rendered, per figure: " << b.probe.value("font_px", nlohmann::json()).dump();
  EXPECT_TRUE(b.probe.value("overlaps", nlohmann::json::array()).empty())
      << "texts drawn over each other: " << b.probe.value("overlaps", nlohmann::json()).dump();
}

// Where test artefacts (screenshots) are kept: <build dir>/test-artifacts.
inline std::string ArtifactDir() {
  const std::string d = std::string(FLOAT_BIN_DIR) + "/../test-artifacts";
  std::string cmd = "mkdir -p '" + d + "'";
  if (std::system(cmd.c_str()) != 0) return "/tmp";
  return d;
}

}  // namespace flt::test
