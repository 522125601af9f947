#include "ident/flightlog/ulog_reader.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "ident/io/progress.h"

namespace flt::flightlog {

int UlogTopic::field(const std::string& n) const {
  for (size_t i = 0; i < fields.size(); ++i)
    if (fields[i] == n) return static_cast<int>(i);
  return -1;
}

const UlogTopic* UlogFile::find(const std::string& name, int multi_id) const {
  for (const auto& t : topics)
    if (t.name == name && t.multi_id == multi_id) return &t;
  return nullptr;
}

namespace {

struct Field {
  std::string type, name;
  int count = 1;         // array length (1 for a scalar)
  bool array = false;
};
struct Format {
  std::string name;
  std::vector<Field> fields;
  size_t def_offset = 0;
};

// A numeric leaf of a topic: where it sits in the payload and how to read it.
struct Leaf {
  std::string name;
  size_t offset = 0;
  char kind = 0;  // 'i' signed, 'u' unsigned, 'f' float, 'd' double, 'b' bool
  int size = 0;
};

int PrimitiveSize(const std::string& t, char* kind) {
  static const struct {
    const char* name;
    int size;
    char kind;
  } k[] = {{"int8_t", 1, 'i'},  {"uint8_t", 1, 'u'},  {"int16_t", 2, 'i'}, {"uint16_t", 2, 'u'},
           {"int32_t", 4, 'i'}, {"uint32_t", 4, 'u'}, {"int64_t", 8, 'i'}, {"uint64_t", 8, 'u'},
           {"float", 4, 'f'},   {"double", 8, 'd'},   {"bool", 1, 'b'},    {"char", 1, 'c'}};
  for (const auto& e : k)
    if (t == e.name) {
      if (kind) *kind = e.kind;
      return e.size;
    }
  return 0;
}

uint64_t Le(const unsigned char* p, int n) {
  uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

double ReadLeaf(const unsigned char* p, const Leaf& l) {
  const uint64_t u = Le(p, l.size);
  switch (l.kind) {
    case 'u': case 'b': return static_cast<double>(u);
    case 'i': {
      const int sh = 64 - 8 * l.size;
      return static_cast<double>(static_cast<int64_t>(u << sh) >> sh);
    }
    case 'f': {
      float f;
      const uint32_t w = static_cast<uint32_t>(u);
      std::memcpy(&f, &w, 4);
      return f;
    }
    case 'd': {
      double d;
      std::memcpy(&d, &u, 8);
      return d;
    }
  }
  return std::nan("");
}

class Reader {
 public:
  Reader(std::string_view b, const std::string& src, const std::set<std::string>& wanted, Progress* pr, UlogFile* out)
      : d_(reinterpret_cast<const unsigned char*>(b.data())), n_(b.size()), src_(src), wanted_(wanted), progress_(pr),
        out_(out) {}

  bool Run(std::string* error) {
    err_ = error;
    static const unsigned char magic[7] = {0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35};
    if (n_ < 16 || std::memcmp(d_, magic, 7) != 0) return Fail(0, "not a ULog file (the first 7 bytes are not 'ULog' 01 12 35)");
    out_->version = d_[7];
    if (out_->version > 1) out_->notes.push_back("ULog version " + std::to_string(out_->version) + " (the specification has 0 and 1): read as 1");
    out_->start_us = Le(d_ + 8, 8);
    size_t p = 16;
    bool first = true;
    // Appended data (flag bit 0): the main part ends at the first appended offset, where a
    // message may be cut; reading goes on from each offset in turn.
    std::vector<size_t> appended;
    size_t limit = n_;
    while (p < n_) {
      if (p + 3 > limit || p + 3 + Le(d_ + p, 2) > limit) {
        if (appended.empty()) return Truncated(p);
        p = appended.front();
        appended.erase(appended.begin());
        limit = appended.empty() ? n_ : appended.front();
        continue;
      }
      const size_t size = Le(d_ + p, 2);
      const char type = static_cast<char>(d_[p + 2]);
      const size_t body = p + 3;
      if (type == 'B') {
        if (!first) return Fail(p, "a flag-bits message ('B') after the first message");
        if (size < 40) return Fail(p, "flag-bits message of " + std::to_string(size) + " bytes (40 expected)");
        const unsigned char* incompat = d_ + body + 8;
        if (incompat[0] & ~1u) return Fail(body + 8, "unknown incompatible flag bits: this log cannot be read safely");
        for (int i = 1; i < 8; ++i)
          if (incompat[i]) return Fail(body + 8 + i, "unknown incompatible flag bits: this log cannot be read safely");
        if (incompat[0] & 1u) {
          for (int i = 0; i < 3; ++i) {
            const uint64_t off = Le(d_ + body + 16 + 8 * i, 8);
            if (off == 0) continue;
            if (off < body + size || off > n_)
              return Fail(body + 16 + 8 * i, "appended-data offset " + std::to_string(off) + " outside the file");
            appended.push_back(static_cast<size_t>(off));
          }
          std::sort(appended.begin(), appended.end());
          limit = appended.empty() ? n_ : appended.front();
        }
      } else if (first && out_->version >= 1) {
        out_->notes.push_back("no flag-bits message first (an older writer)");
      }
      first = false;
      if (!Message(type, p, body, size)) return false;
      p = body + size;
      if (progress_ && ++messages_ % 65536 == 0 && progress_->due())
        progress_->Show(ReadProgressLine(messages_, p, n_, ProgressSeconds() - t_start_));
    }
    if (progress_) progress_->Finish();
    return true;
  }

 private:
  bool Fail(size_t off, const std::string& what) {
    *err_ = src_ + ":offset " + std::to_string(off) + ": " + what;
    return false;
  }
  bool Truncated(size_t p) {
    out_->notes.push_back("the last " + std::to_string(n_ - p) + " bytes (from offset " + std::to_string(p) +
                          ") are a message cut off by the end of the file: ignored");
    if (progress_) progress_->Finish();
    return true;
  }

  bool ParseFormat(size_t off, std::string_view s) {
    const auto colon = s.find(':');
    if (colon == std::string_view::npos || colon == 0) return Fail(off, "format without 'name:'");
    Format f;
    f.name = std::string(s.substr(0, colon));
    f.def_offset = off;
    std::string_view rest = s.substr(colon + 1);
    while (!rest.empty()) {
      const auto semi = rest.find(';');
      std::string_view item = rest.substr(0, semi);
      rest = semi == std::string_view::npos ? std::string_view() : rest.substr(semi + 1);
      if (item.empty()) continue;
      const auto sp = item.find(' ');
      if (sp == std::string_view::npos || sp == 0 || sp + 1 >= item.size())
        return Fail(off, "format '" + f.name + "': field '" + std::string(item) + "' is not 'type name'");
      Field fl;
      fl.type = std::string(item.substr(0, sp));
      fl.name = std::string(item.substr(sp + 1));
      const auto br = fl.type.find('[');
      if (br != std::string::npos) {
        if (fl.type.back() != ']' || br == 0) return Fail(off, "format '" + f.name + "': bad array type '" + fl.type + "'");
        const std::string num = fl.type.substr(br + 1, fl.type.size() - br - 2);
        if (num.empty() || num.size() > 5 || num.find_first_not_of("0123456789") != std::string::npos)
          return Fail(off, "format '" + f.name + "': bad array length in '" + fl.type + "'");
        fl.count = std::stoi(num);
        fl.array = true;
        fl.type = fl.type.substr(0, br);
      }
      f.fields.push_back(std::move(fl));
    }
    formats_[f.name] = std::move(f);
    return true;
  }

  // Size of a format (recursively through nested formats) and its numeric leaves.
  bool Layout(const std::string& name, const std::string& prefix, size_t base, int depth, std::vector<Leaf>* leaves,
              size_t* size, size_t off) {
    if (depth > 8) return Fail(off, "formats nested deeper than 8 (or a cycle) at '" + name + "'");
    const auto it = formats_.find(name);
    if (it == formats_.end()) return Fail(off, "no format '" + name + "' for a subscribed or nested message");
    size_t o = 0;
    for (const auto& fl : it->second.fields) {
      char kind = 0;
      const int ps = PrimitiveSize(fl.type, &kind);
      for (int i = 0; i < fl.count; ++i) {
        const std::string nm = prefix + fl.name + (fl.array ? "[" + std::to_string(i) + "]" : "");
        if (ps > 0) {
          if (kind != 'c' && fl.name.rfind("_padding", 0) != 0 && leaves) leaves->push_back({nm, base + o, kind, ps});
          o += ps;
        } else {
          size_t sub = 0;
          if (!Layout(fl.type, nm + ".", base + o, depth + 1, leaves, &sub, off)) return false;
          if (sub == 0) return Fail(off, "format '" + fl.type + "' nested in '" + name + "' has no fields");
          o += sub;
        }
        if (o > 65535) return Fail(off, "format '" + name + "' is larger than a message can be");
      }
    }
    *size = o;
    return true;
  }

  bool Message(char type, size_t p, size_t body, size_t size) {
    const unsigned char* b = d_ + body;
    switch (type) {
      case 'F':
        return ParseFormat(p, std::string_view(reinterpret_cast<const char*>(b), size));
      case 'I':
      case 'M':
      case 'P':
      case 'Q': {
        const size_t skip = type == 'M' || type == 'Q' ? 1 : 0;
        if (size < skip + 1) return Fail(p, std::string("'") + type + "' message too short");
        const size_t kl = b[skip];
        if (skip + 1 + kl > size) return Fail(p, std::string("'") + type + "' message: key longer than the message");
        const std::string key(reinterpret_cast<const char*>(b + skip + 1), kl);
        const auto sp = key.find(' ');
        if (type == 'I' && sp != std::string::npos && key.rfind("char[", 0) == 0)
          out_->info[key.substr(sp + 1)] =
              std::string(reinterpret_cast<const char*>(b + skip + 1 + kl), size - skip - 1 - kl);
        return true;
      }
      case 'A': {
        if (size < 4) return Fail(p, "subscription message too short");
        const int multi = b[0];
        const uint16_t id = static_cast<uint16_t>(Le(b + 1, 2));
        const std::string name(reinterpret_cast<const char*>(b + 3), size - 3);
        if (subs_.count(id)) return Fail(p, "message id " + std::to_string(id) + " subscribed twice");
        Sub s;
        s.wanted = wanted_.count(name) > 0;
        if (s.wanted) {
          if (!Layout(name, "", 0, 0, &s.leaves, &s.size, p)) return false;
          s.ts = -1;
          for (size_t i = 0; i < s.leaves.size(); ++i)
            if (s.leaves[i].name == "timestamp") s.ts = static_cast<int>(i);
          if (s.ts < 0 || s.leaves[s.ts].size != 8) return Fail(p, "topic '" + name + "' has no uint64 'timestamp' field");
          s.topic = static_cast<int>(out_->topics.size());
          UlogTopic t;
          t.name = name;
          t.multi_id = multi;
          for (const auto& l : s.leaves) t.fields.push_back(l.name);
          t.values.resize(s.leaves.size());
          out_->topics.push_back(std::move(t));
        } else if (!formats_.count(name)) {
          return Fail(p, "subscription to '" + name + "' before its format");
        }
        subs_[id] = std::move(s);
        return true;
      }
      case 'R': {
        if (size < 2) return Fail(p, "unsubscription message too short");
        subs_.erase(static_cast<uint16_t>(Le(b, 2)));
        return true;
      }
      case 'D': {
        if (size < 2) return Fail(p, "data message too short");
        const uint16_t id = static_cast<uint16_t>(Le(b, 2));
        const auto it = subs_.find(id);
        if (it == subs_.end()) return Fail(p, "data for message id " + std::to_string(id) + ", which no subscription names");
        const Sub& s = it->second;
        if (!s.wanted) return true;
        const unsigned char* payload = b + 2;
        const size_t len = size - 2;
        UlogTopic& t = out_->topics[s.topic];
        for (size_t i = 0; i < s.leaves.size(); ++i) {
          const Leaf& l = s.leaves[i];
          if (l.offset + l.size > len)
            return Fail(p, "data of '" + t.name + "' is " + std::to_string(len) + " bytes, its field '" + l.name +
                               "' ends at byte " + std::to_string(l.offset + l.size));
          t.values[i].push_back(ReadLeaf(payload + l.offset, l));
        }
        t.timestamp_us.push_back(static_cast<uint64_t>(Le(payload + s.leaves[s.ts].offset, 8)));
        return true;
      }
      case 'O': {
        if (size >= 2) {
          ++out_->dropouts;
          out_->dropout_s += Le(b, 2) * 1e-3;
        }
        return true;
      }
      default:  // 'B' (handled), 'L', 'C', 'S' and types this reader does not know: skipped
        return true;
    }
  }

  struct Sub {
    bool wanted = false;
    int topic = -1, ts = -1;
    std::vector<Leaf> leaves;
    size_t size = 0;
  };
  const unsigned char* d_;
  size_t n_;
  std::string src_;
  const std::set<std::string>& wanted_;
  Progress* progress_;
  UlogFile* out_;
  std::string* err_ = nullptr;
  std::map<std::string, Format> formats_;
  std::map<uint16_t, Sub> subs_;
  uint64_t messages_ = 0;
  double t_start_ = ProgressSeconds();
};

}  // namespace

bool ReadUlog(std::string_view bytes, const std::string& source, const std::set<std::string>& wanted, Progress* progress,
              UlogFile* out, std::string* error) {
  *out = UlogFile{};
  Reader r(bytes, source, wanted, progress, out);
  return r.Run(error);
}

}  // namespace flt::flightlog
