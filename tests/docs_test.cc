// The docs stay true to the tools: README.md fits on a screen and starts with the two
// commands; no relative link in README.md or docs/*.md is dead (files and #anchors); every
// docs page is reachable from the README; and every flag a page shows for one of our tools is
// in that tool's --help (command lines: the tool's, or its subcommand's, help; a flag quoted
// alone in prose: the help of some tool, or a script's documented options). It checks what is
// written against what --help prints, so a flag added to a tool and its page later needs no
// change here.
// GCC 12 at -O1 with the sanitizers warns falsely inside libstdc++'s <regex> (std::function in
// its NFA states "may be used uninitialized"); -Werror would fail the sanitizer build on it.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "tests/test_util.h"

namespace flt {
namespace {

namespace fs = std::filesystem;

struct Page {
  std::string path;  // relative to the source dir, e.g. docs/px4.md
  std::vector<std::string> lines;
};

std::vector<Page> ReadPages() {
  std::vector<Page> pages;
  std::vector<std::string> paths = {"README.md"};
  std::vector<std::string> docs;
  for (const auto& e : fs::directory_iterator(std::string(FLOAT_SOURCE_DIR) + "/docs"))
    if (e.path().extension() == ".md") docs.push_back("docs/" + e.path().filename().string());
  std::sort(docs.begin(), docs.end());
  paths.insert(paths.end(), docs.begin(), docs.end());
  for (const auto& p : paths) {
    Page page{p, {}};
    std::istringstream in(test::ReadFile(std::string(FLOAT_SOURCE_DIR) + "/" + p));
    for (std::string l; std::getline(in, l);) page.lines.push_back(l);
    pages.push_back(page);
  }
  return pages;
}

bool IsFence(const std::string& l) { return l.rfind("```", 0) == 0 || l.rfind("~~~", 0) == 0; }
bool IsIndentedCode(const std::string& l) { return l.rfind("    ", 0) == 0 || l.rfind("\t", 0) == 0; }

// The page's prose (code blocks blanked, inline code spans removed) and its code: the lines of
// code blocks (continuations joined) and the inline code spans.
struct Split {
  std::vector<std::string> prose;
  std::vector<std::string> code_lines;   // from code blocks
  std::vector<std::string> code_spans;   // inline `...`
};

Split SplitPage(const Page& p) {
  Split s;
  bool fenced = false, prev_blank = true, in_indented = false;
  std::string pending;
  for (const std::string& l : p.lines) {
    if (IsFence(l)) {
      fenced = !fenced;
      s.prose.emplace_back();
      continue;
    }
    const bool blank = l.find_first_not_of(" \t") == std::string::npos;
    // An indented block starts after a blank line (not inside a list item's continuation).
    if (!fenced && IsIndentedCode(l) && !blank && (prev_blank || in_indented)) in_indented = true;
    else if (!blank) in_indented = false;
    if (fenced || (in_indented && !blank)) {
      std::string c = fenced ? l : l.substr(l[0] == '\t' ? 1 : 4);
      if (!c.empty() && c.back() == '\\') {
        pending += c.substr(0, c.size() - 1) + " ";
      } else {
        s.code_lines.push_back(pending + c);
        pending.clear();
      }
      s.prose.emplace_back();
    } else {
      std::string text;
      size_t i = 0;
      while (i < l.size()) {
        if (l[i] == '`') {
          size_t j = l.find('`', i + 1);
          if (j == std::string::npos) j = l.size();
          s.code_spans.push_back(l.substr(i + 1, j - i - 1));
          i = j + 1;
        } else {
          text += l[i++];
        }
      }
      s.prose.push_back(text);
    }
    prev_blank = blank;
  }
  return s;
}

// GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens.
std::string Slug(const std::string& heading) {
  std::string s;
  for (unsigned char c : heading) {
    if (std::isalnum(c)) s += static_cast<char>(std::tolower(c));
    else if (c == ' ' || c == '-') s += '-';
    else if (c == '_' || c >= 0x80) s += static_cast<char>(c);
  }
  return s;
}

std::set<std::string> Anchors(const Page& p) {
  std::set<std::string> out;
  std::map<std::string, int> seen;
  bool fenced = false;
  for (const std::string& l : p.lines) {
    if (IsFence(l)) fenced = !fenced;
    if (fenced || l.rfind("#", 0) != 0) continue;
    const size_t b = l.find_first_not_of('#');
    if (b == std::string::npos || l[b] != ' ') continue;
    std::string slug = Slug(l.substr(b + 1));
    const int n = seen[slug]++;
    out.insert(n == 0 ? slug : slug + "-" + std::to_string(n));
  }
  return out;
}

struct Link {
  std::string page, target;
  int line;
};

std::vector<Link> RelativeLinks(const Page& p) {
  std::vector<Link> out;
  const Split s = SplitPage(p);
  static const std::regex link(R"(\]\(([^)\s]+)(\s+"[^"]*")?\))");
  for (size_t i = 0; i < s.prose.size(); ++i)
    for (std::sregex_iterator m(s.prose[i].begin(), s.prose[i].end(), link), end; m != end; ++m) {
      const std::string t = (*m)[1];
      if (t.rfind("http://", 0) == 0 || t.rfind("https://", 0) == 0 || t.rfind("mailto:", 0) == 0) continue;
      out.push_back({p.path, t, static_cast<int>(i + 1)});
    }
  return out;
}

TEST(Docs, ReadmeFitsOnAScreenAndStartsWithTheTwoCommands) {
  const std::vector<Page> pages = ReadPages();
  const Page& readme = pages.front();
  EXPECT_LE(readme.lines.size(), 150u) << "README.md has " << readme.lines.size() << " lines; move detail to docs/";
  const Split s = SplitPage(readme);
  ASSERT_GE(s.code_lines.size(), 2u);
  EXPECT_EQ(s.code_lines[0], "./scripts/run-example.sh");
  EXPECT_EQ(s.code_lines[1], "./scripts/test.sh");
  for (const char* script : {"scripts/run-example.sh", "scripts/test.sh"}) {
    const fs::path p = fs::path(FLOAT_SOURCE_DIR) / script;
    ASSERT_TRUE(fs::exists(p)) << script;
    EXPECT_NE(fs::status(p).permissions() & fs::perms::owner_exec, fs::perms::none) << script << " is not executable";
  }
}

TEST(Docs, NoDeadRelativeLinkAndEveryPageIsReachable) {
  const std::vector<Page> pages = ReadPages();
  std::map<std::string, const Page*> by_path;
  for (const Page& p : pages) by_path[p.path] = &p;
  std::map<std::string, std::set<std::string>> links_to;  // page -> pages it links
  int checked = 0;
  for (const Page& p : pages)
    for (const Link& l : RelativeLinks(p)) {
      ++checked;
      const size_t hash = l.target.find('#');
      const std::string file = l.target.substr(0, hash);
      const std::string anchor = hash == std::string::npos ? "" : l.target.substr(hash + 1);
      const fs::path dir = fs::path(p.path).parent_path();
      const std::string rel = file.empty() ? p.path : (dir / file).lexically_normal().string();
      const bool exists = fs::exists(fs::path(FLOAT_SOURCE_DIR) / rel);
      EXPECT_TRUE(exists) << p.path << ":" << l.line << ": link to " << l.target << ": no such file " << rel;
      if (!exists) continue;
      links_to[p.path].insert(rel);
      if (!anchor.empty()) {
        auto it = by_path.find(rel);
        ASSERT_NE(it, by_path.end()) << p.path << ":" << l.line << ": anchor into a non-page " << l.target;
        const auto anchors = Anchors(*it->second);
        EXPECT_TRUE(anchors.count(anchor)) << p.path << ":" << l.line << ": link to " << l.target << ": no heading '"
                                           << anchor << "' in " << rel;
      }
    }
  EXPECT_GT(checked, 10);
  // Reachability from the README.
  std::set<std::string> reached = {"README.md"};
  std::vector<std::string> todo = {"README.md"};
  while (!todo.empty()) {
    const std::string p = todo.back();
    todo.pop_back();
    for (const std::string& q : links_to[p])
      if (by_path.count(q) && reached.insert(q).second) todo.push_back(q);
  }
  for (const Page& p : pages)
    EXPECT_TRUE(reached.count(p.path)) << p.path << " is not reachable from README.md: add it to the README's documentation table";
}

// ---- flags against --help ----------------------------------------------------------------

bool IsOurTool(const std::string& name) {
  if (name.find_first_of("*?[") != std::string::npos) return false;  // a pattern in prose, not a command
  return name == "float-ident" || name == "float-sim" || name == "float-runtime" || name.rfind("float-bench-", 0) == 0;
}

class Helps {
 public:
  // The help text of TOOL (sub empty) or TOOL SUB; "" with *missing set when not built.
  const std::string& Get(const std::string& tool, const std::string& sub, bool* missing) {
    *missing = !test::FileExists(std::string(FLOAT_BIN_DIR) + "/" + tool);
    const std::string key = tool + " " + sub;
    auto it = cache_.find(key);
    if (it != cache_.end()) return it->second;
    std::string text;
    if (!*missing) text = test::RunTool(tool, (sub.empty() ? "" : sub + " ") + "--help").out;
    return cache_[key] = text;
  }
  // The subcommands TOOL --help lists (CLI11: a "SUBCOMMANDS:" section, one per line).
  std::set<std::string> Subcommands(const std::string& tool) {
    bool missing;
    std::istringstream in(Get(tool, "", &missing));
    std::set<std::string> out;
    bool in_section = false;
    for (std::string l; std::getline(in, l);) {
      std::string up = l;
      for (char& c : up) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      if (up.rfind("SUBCOMMANDS:", 0) == 0) {
        in_section = true;
        continue;
      }
      if (!in_section) continue;
      if (l.find_first_not_of(' ') == std::string::npos || l[0] != ' ') {
        if (!out.empty()) break;
        continue;
      }
      if (l.find_first_not_of(' ') != 2) continue;  // a wrapped description, not a name
      std::istringstream w(l);
      std::string name;
      w >> name;
      out.insert(name);
    }
    return out;
  }
  // Every help text of every tool that is built, for flags quoted in prose.
  std::string All() {
    std::string all;
    for (const char* t : {"float-ident", "float-sim", "float-runtime", "float-bench-ident", "float-bench-alloc",
                          "float-bench-sim", "float-bench-diagnose"}) {
      bool missing;
      all += Get(t, "", &missing);
      if (missing) continue;
      for (const std::string& sub : Subcommands(t)) all += Get(t, sub, &missing);
    }
    // The scripts' own options, which their header comments document (scripts/px4-sitl.sh ...).
    for (const auto& e : fs::directory_iterator(std::string(FLOAT_SOURCE_DIR) + "/scripts"))
      if (e.path().extension() == ".sh") all += test::ReadFile(e.path().string());
    return all;
  }

 private:
  std::map<std::string, std::string> cache_;
};

bool HelpShows(const std::string& help, const std::string& flag) {
  size_t p = 0;
  auto word = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_'; };
  while ((p = help.find(flag, p)) != std::string::npos) {
    const bool left = p == 0 || !word(help[p - 1]);
    const size_t e = p + flag.size();
    const bool right = e >= help.size() || !word(help[e]);
    if (left && right) return true;
    p = e;
  }
  return false;
}

// Shell-like words of one command (quotes respected, a '#' word starts a comment).
std::vector<std::string> Words(const std::string& cmd) {
  std::vector<std::string> out;
  std::string w;
  char quote = 0;
  bool have = false;
  for (char c : cmd) {
    if (quote) {
      if (c == quote) quote = 0;
      else w += c;
    } else if (c == '\'' || c == '"') {
      quote = c;
      have = true;
    } else if (c == ' ' || c == '\t') {
      if (have || !w.empty()) out.push_back(w);
      w.clear();
      have = false;
    } else {
      w += c;
    }
  }
  if (have || !w.empty()) out.push_back(w);
  for (size_t i = 0; i < out.size(); ++i)
    if (!out[i].empty() && out[i][0] == '#') {
      out.resize(i);
      break;
    }
  return out;
}

// The flags of a word list: --name (up to '=') and single-letter -x; brackets of optional parts dropped.
std::vector<std::string> Flags(const std::vector<std::string>& words) {
  std::vector<std::string> out;
  static const std::regex long_flag(R"(^--[A-Za-z0-9][A-Za-z0-9-]*)"), short_flag(R"(^-[A-Za-z]$)");
  for (std::string w : words) {
    while (!w.empty() && (w[0] == '[' || w[0] == '(')) w.erase(0, 1);
    while (!w.empty() && (w.back() == ']' || w.back() == ')' || w.back() == ',')) w.pop_back();
    std::smatch m;
    if (std::regex_search(w, m, long_flag)) out.push_back(m.str());
    else if (std::regex_match(w, short_flag)) out.push_back(w);
  }
  return out;
}

// One command line into its commands (split at && || | ; &).
std::vector<std::string> Commands(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (c == '|' || c == ';' || c == '&') {
      out.push_back(cur);
      cur.clear();
      if (i + 1 < line.size() && line[i + 1] == c) ++i;
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

TEST(Docs, EveryFlagShownForAToolIsInItsHelp) {
  Helps helps;
  int checked = 0;
  std::set<std::string> skipped_tools;
  std::string all;  // every help text and script, read once
  const std::vector<Page> pages = ReadPages();
  for (const Page& p : pages) {
    const Split s = SplitPage(p);
    std::vector<std::string> lines = s.code_lines;
    lines.insert(lines.end(), s.code_spans.begin(), s.code_spans.end());
    for (const std::string& line : lines)
      for (const std::string& cmd : Commands(line)) {
        std::vector<std::string> w = Words(cmd);
        size_t k = 0;
        while (k < w.size() && w[k].find('=') != std::string::npos && w[k][0] != '-') ++k;  // VAR=value
        if (k >= w.size()) continue;
        const std::string tool = fs::path(w[k]).filename().string();
        if (!IsOurTool(tool)) continue;
        bool missing;
        helps.Get(tool, "", &missing);
        if (missing) {
          skipped_tools.insert(tool);
          continue;
        }
        std::string sub;
        if (k + 1 < w.size() && w[k + 1][0] != '-') {
          const auto subs = helps.Subcommands(tool);
          if (!subs.empty()) {
            EXPECT_TRUE(subs.count(w[k + 1])) << p.path << ": `" << cmd << "`: " << tool << " has no subcommand '"
                                              << w[k + 1] << "'";
            if (subs.count(w[k + 1])) sub = w[k + 1];
          }
        }
        const std::string& help = helps.Get(tool, sub, &missing);
        for (const std::string& f : Flags({w.begin() + static_cast<long>(k) + 1, w.end()})) {
          ++checked;
          EXPECT_TRUE(HelpShows(help, f)) << p.path << ": `" << cmd << "`: " << f << " is not in `" << tool
                                          << (sub.empty() ? "" : " " + sub) << " --help`";
        }
      }
    // A flag quoted alone in prose (`--settle`, `--fault KIND@T`) must be some tool's.
    if (all.empty()) all = helps.All();
    for (const std::string& span : s.code_spans) {
      if (span.rfind("--", 0) != 0) continue;
      for (const std::string& f : Flags(Words(span))) {
        ++checked;
        EXPECT_TRUE(HelpShows(all, f)) << p.path << ": `" << span << "`: " << f << " is in no tool's --help";
      }
    }
  }
  for (const std::string& t : skipped_tools) std::printf("not built in this tree, its flags not checked: %s\n", t.c_str());
  EXPECT_GT(checked, 50);
}

}  // namespace
}  // namespace flt
