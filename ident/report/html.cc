#include "ident/report/html.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

namespace flt::report {

namespace {

const char* kMarker = "<!--flt-figure-->";

const char* kStyle = R"CSS(
:root { --ink:#1b1f24; --muted:#57606a; --line:#d0d7de; --bg:#f6f8fa; --warn:#9a6700; --bad:#cf222e; --good:#1a7f37; }
* { box-sizing: border-box; }
body { font-family: "DejaVu Sans", "Helvetica Neue", Arial, sans-serif; color: var(--ink); margin: 0 auto;
       max-width: 1280px; padding: 24px 32px 48px; line-height: 1.45; font-size: 15px; background: #fff; }
header { border-bottom: 3px solid var(--ink); margin-bottom: 18px; padding-bottom: 8px; }
h1 { font-size: 26px; margin: 0 0 4px; }
.subtitle { color: var(--muted); margin: 0; }
h2 { font-size: 20px; margin: 34px 0 10px; padding-bottom: 4px; border-bottom: 1px solid var(--line); }
h3 { font-size: 16px; margin: 22px 0 8px; }
nav.toc { background: var(--bg); border: 1px solid var(--line); border-radius: 6px; padding: 8px 14px; margin: 12px 0; }
nav.toc ol { margin: 4px 0; padding-left: 22px; columns: 2; }
nav.toc a { color: #0969da; text-decoration: none; }
table { border-collapse: collapse; margin: 8px 0 14px; font-size: 14px; }
th, td { border: 1px solid var(--line); padding: 4px 9px; text-align: left; vertical-align: top; }
th { background: var(--bg); font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr.warn td { background: #fff8c5; }
tr.bad td { background: #ffebe9; }
.note { border-left: 4px solid var(--warn); background: #fff8c5; padding: 6px 12px; margin: 8px 0; }
.side { display: flex; flex-wrap: wrap; gap: 0 28px; align-items: flex-start; }
.grid { display: grid; gap: 14px; margin: 8px 0; }
figure.plot { margin: 0 0 10px; border: 1px solid var(--line); border-radius: 6px; padding: 6px; background: #fff;
              break-inside: avoid; page-break-inside: avoid; }
figure.plot svg { display: block; width: 100%; height: auto; }
figcaption { color: var(--muted); font-size: 13px; padding: 4px 4px 0; }
code { font-family: "DejaVu Sans Mono", monospace; font-size: 13px; background: var(--bg); padding: 0 3px; }
pre { font-family: "DejaVu Sans Mono", monospace; font-size: 12px; background: var(--bg); padding: 8px; overflow-x: auto;
      white-space: pre-wrap; word-break: break-all; }
@media print {
  body { max-width: none; padding: 0; font-size: 11pt; }
  nav.toc { display: none; }
  h2 { break-after: avoid; page-break-after: avoid; }
  .grid { grid-template-columns: 1fr 1fr !important; }
  a { color: inherit; text-decoration: none; }
}
@page { size: A4; margin: 14mm; }
)CSS";

bool IdChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'; }

}  // namespace

std::string Escape(std::string_view text) {
  std::string s;
  s.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        s += "&amp;";
        break;
      case '<':
        s += "&lt;";
        break;
      case '>':
        s += "&gt;";
        break;
      case '"':
        s += "&quot;";
        break;
      case '\'':
        s += "&#39;";
        break;
      default:
        s += c;
    }
  }
  return s;
}

std::string Num(double v, int digits) {
  if (!std::isfinite(v)) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

std::string Fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

std::string InlineSvg(const std::string& svg, const std::string& id_prefix, const std::string& label) {
  size_t start = svg.find("<svg");
  if (start == std::string::npos) return "";
  std::string_view in(svg);
  in.remove_prefix(start);
  // Pass 1: every id the document defines.
  std::set<std::string, std::less<>> ids;
  for (size_t p = in.find("id="); p != std::string_view::npos; p = in.find("id=", p + 3)) {
    if (p == 0 || !std::isspace(static_cast<unsigned char>(in[p - 1])) || p + 3 >= in.size()) continue;
    const char q = in[p + 3];
    if (q != '\'' && q != '"') continue;
    const size_t e = in.find(q, p + 4);
    if (e != std::string_view::npos) ids.emplace(in.substr(p + 4, e - p - 4));
  }
  // Pass 2: rewrite definitions (id='x') and references (#x followed by a quote or ')').
  std::string out;
  out.reserve(in.size() + 4096);
  // gnuplot repeats a plot group (same id) when it redraws an opaque key; later copies get a
  // suffix so that ids stay unique (references point at gnuplot's symbols, defined once).
  std::map<std::string, int, std::less<>> defined;
  for (size_t i = 0; i < in.size();) {
    if (in[i] == '#' ||
        (in.compare(i, 3, "id=") == 0 && i > 0 && std::isspace(static_cast<unsigned char>(in[i - 1])))) {
      const bool def = in[i] != '#';
      const size_t name_at = def ? i + 4 : i + 1;
      if (def && (name_at > in.size() || (in[i + 3] != '\'' && in[i + 3] != '"'))) {
        out += in[i++];
        continue;
      }
      size_t e = name_at;
      while (e < in.size() && IdChar(in[e])) ++e;
      const std::string_view name = in.substr(name_at, e - name_at);
      const bool ref_ok = def || (e < in.size() && (in[e] == '\'' || in[e] == '"' || in[e] == ')'));
      if (ref_ok && ids.count(name)) {
        out.append(in.substr(i, name_at - i));
        out += id_prefix;
        out += name;
        if (def) {
          const int k = defined[std::string(name)]++;
          if (k > 0) out += "-" + std::to_string(k + 1);
        }
        i = e;
        continue;
      }
    }
    out += in[i++];
  }
  // Name the figure (gnuplot titles every document "Gnuplot").
  const size_t t = out.find("<title>Gnuplot</title>");
  if (t != std::string::npos) out.replace(t, 22, "<title>" + Escape(label) + "</title>");
  const size_t open_end = out.find('>');
  if (open_end != std::string::npos) out.insert(open_end, " role=\"img\" aria-label=\"" + Escape(label) + "\"");
  return out;
}

HtmlPage::HtmlPage(std::string title, std::string subtitle)
    : title_(std::move(title)), subtitle_(std::move(subtitle)) {}

void HtmlPage::Section(const std::string& title, const std::string& anchor) {
  toc_.emplace_back(title, anchor);
  body_ += "<h2 id=\"" + Escape(anchor) + "\">" + Escape(title) + "</h2>\n";
}
void HtmlPage::Subsection(const std::string& title) { body_ += "<h3>" + Escape(title) + "</h3>\n"; }
void HtmlPage::Paragraph(const std::string& text) { body_ += "<p>" + Escape(text) + "</p>\n"; }
void HtmlPage::Note(const std::string& text) { body_ += "<p class=\"note\">" + Escape(text) + "</p>\n"; }
void HtmlPage::Raw(const std::string& html) { body_ += html; }

void HtmlPage::Table(const std::vector<std::string>& header, const std::vector<std::vector<std::string>>& rows,
                     const std::vector<int>& numeric, const std::string& css_class) {
  auto is_num = [&](int c) { return std::find(numeric.begin(), numeric.end(), c) != numeric.end(); };
  body_ += css_class.empty() ? "<table>\n<thead><tr>" : "<table class=\"" + Escape(css_class) + "\">\n<thead><tr>";
  for (const auto& h : header) body_ += "<th>" + Escape(h) + "</th>";
  body_ += "</tr></thead>\n<tbody>\n";
  for (const auto& r : rows) {
    body_ += "<tr>";
    for (size_t c = 0; c < r.size(); ++c)
      body_ += (is_num(static_cast<int>(c)) ? "<td class=\"num\">" : "<td>") + Escape(r[c]) + "</td>";
    body_ += "</tr>\n";
  }
  body_ += "</tbody></table>\n";
}

void HtmlPage::BeginGrid(int min_px) {
  body_ += "<div class=\"grid\" style=\"grid-template-columns: repeat(auto-fill, minmax(" + std::to_string(min_px) +
           "px, 1fr))\">\n";
}
void HtmlPage::EndGrid() { body_ += "</div>\n"; }

void HtmlPage::Figure(GnuplotFigure fig, const std::string& caption) {
  figures_.push_back(std::move(fig));
  captions_.push_back(caption);
  body_ += kMarker;
}

bool HtmlPage::Render(const GnuplotOptions& opt, std::string* html, std::string* error) const {
  std::vector<std::string> svgs;
  if (!RenderSvgs(figures_, opt, &svgs, error)) return false;
  std::string& s = *html;
  s = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      "<meta name=\"generator\" content=\"float-toolchain " FLOAT_VERSION "\">\n<title>" +
      Escape(title_) + "</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n<header><h1>" + Escape(title_) +
      "</h1><p class=\"subtitle\">" + Escape(subtitle_) + "</p></header>\n";
  if (!toc_.empty()) {
    s += "<nav class=\"toc\"><strong>Contents</strong><ol>";
    for (const auto& [t, a] : toc_) s += "<li><a href=\"#" + Escape(a) + "\">" + Escape(t) + "</a></li>";
    s += "</ol></nav>\n";
  }
  const std::string marker = kMarker;
  size_t pos = 0, fig = 0;
  for (size_t m = body_.find(marker); m != std::string::npos; m = body_.find(marker, pos)) {
    s.append(body_, pos, m - pos);
    const std::string& cap = captions_[fig];
    s += "<figure class=\"plot\" id=\"figure-" + std::to_string(fig + 1) + "\">\n";
    s += InlineSvg(svgs[fig], "f" + std::to_string(fig + 1) + "-", cap);
    s += "\n<figcaption>Figure " + std::to_string(fig + 1) + ". " + Escape(cap) + "</figcaption>\n</figure>\n";
    ++fig;
    pos = m + marker.size();
  }
  s.append(body_, pos, std::string::npos);
  s += "</body>\n</html>\n";
  return true;
}

}  // namespace flt::report
