#include "runtime/model/polynomial.h"

#include <algorithm>
#include <charconv>

namespace flt {

int Monomial::degree() const {
  int d = 0;
  for (int i = 0; i < num_factors; ++i) d += pow[i];
  return d;
}

int Monomial::power_of(int v) const {
  for (int i = 0; i < num_factors; ++i)
    if (var[i] == v) return pow[i];
  return 0;
}

bool Monomial::operator==(const Monomial& o) const {
  if (num_factors != o.num_factors) return false;
  for (int i = 0; i < num_factors; ++i)
    if (var[i] != o.var[i] || pow[i] != o.pow[i]) return false;
  return true;
}

bool Monomial::operator<(const Monomial& o) const {
  if (degree() != o.degree()) return degree() < o.degree();
  for (int i = 0; i < std::min(num_factors, o.num_factors); ++i) {
    if (var[i] != o.var[i]) return var[i] < o.var[i];
    if (pow[i] != o.pow[i]) return pow[i] > o.pow[i];
  }
  return num_factors < o.num_factors;
}

namespace {
bool Insert(Monomial* m, int v, int p, std::string* error) {
  for (int i = 0; i < m->num_factors; ++i) {
    if (m->var[i] == v) {
      if (m->pow[i] + p > kMaxPower) {
        *error = "power above " + std::to_string(kMaxPower);
        return false;
      }
      m->pow[i] = static_cast<uint8_t>(m->pow[i] + p);
      return true;
    }
  }
  if (m->num_factors >= kMaxFactors) {
    *error = "more than " + std::to_string(kMaxFactors) + " distinct variables in one term";
    return false;
  }
  int pos = m->num_factors;
  while (pos > 0 && m->var[pos - 1] > v) {
    m->var[pos] = m->var[pos - 1];
    m->pow[pos] = m->pow[pos - 1];
    --pos;
  }
  m->var[pos] = static_cast<uint8_t>(v);
  m->pow[pos] = static_cast<uint8_t>(p);
  ++m->num_factors;
  return true;
}

std::string_view TrimWs(std::string_view s) {
  while (!s.empty() && s.front() == ' ') s.remove_prefix(1);
  while (!s.empty() && s.back() == ' ') s.remove_suffix(1);
  return s;
}
}  // namespace

bool ParseMonomial(std::string_view text, const std::function<int(std::string_view)>& index_of,
                   Monomial* out, std::string* error) {
  *out = Monomial{};
  text = TrimWs(text);
  if (text == "1") return true;
  if (text.empty()) {
    *error = "empty monomial";
    return false;
  }
  size_t start = 0;
  while (true) {
    size_t star = text.find('*', start);
    std::string_view factor = TrimWs(text.substr(start, star == std::string_view::npos ? text.size() - start : star - start));
    std::string_view name = factor;
    int p = 1;
    size_t caret = factor.find('^');
    if (caret != std::string_view::npos) {
      name = TrimWs(factor.substr(0, caret));
      std::string_view ps = TrimWs(factor.substr(caret + 1));
      auto res = std::from_chars(ps.data(), ps.data() + ps.size(), p);
      if (res.ec != std::errc() || res.ptr != ps.data() + ps.size() || p < 1 || p > kMaxPower) {
        *error = "bad power '" + std::string(ps) + "' in monomial '" + std::string(text) + "' (1.." +
                 std::to_string(kMaxPower) + ")";
        return false;
      }
    }
    if (name.empty()) {
      *error = "empty factor in monomial '" + std::string(text) + "'";
      return false;
    }
    int v = index_of(name);
    if (v < 0) {
      *error = "unknown variable '" + std::string(name) + "' in monomial '" + std::string(text) + "'";
      return false;
    }
    std::string why;
    if (!Insert(out, v, p, &why)) {
      *error = "monomial '" + std::string(text) + "': " + why;
      return false;
    }
    if (star == std::string_view::npos) break;
    start = star + 1;
  }
  return true;
}

std::string FormatMonomial(const Monomial& m, const std::vector<std::string>& names) {
  if (m.num_factors == 0) return "1";
  std::string s;
  for (int i = 0; i < m.num_factors; ++i) {
    if (i) s += '*';
    s += names.at(m.var[i]);
    if (m.pow[i] > 1) s += "^" + std::to_string(m.pow[i]);
  }
  return s;
}

Monomial MakeMonomial(std::initializer_list<std::pair<int, int>> var_pow) {
  Monomial m;
  std::string ignored;
  for (auto [v, p] : var_pow) Insert(&m, v, p, &ignored);
  return m;
}

bool Polynomial::Add(const Monomial& m, double c) {
  for (int k = 0; k < num_terms; ++k) {
    if (monomial[k] == m) {
      coef[k] += c;
      return true;
    }
  }
  if (num_terms >= kMaxTerms) return false;
  monomial[num_terms] = m;
  coef[num_terms] = c;
  ++num_terms;
  return true;
}

bool Polynomial::Uses(int v) const {
  for (int k = 0; k < num_terms; ++k)
    if (monomial[k].power_of(v) > 0) return true;
  return false;
}

}  // namespace flt
