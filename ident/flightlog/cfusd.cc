// The Crazyflie's uSD binary log (realdata/crazyflie-arpl-usd/SOURCE.md), little-endian:
//   u8 0xBC; u16 version (1 or 2); u16 number of event types; per event type: u16 id, its name
//   NUL-terminated, u16 number of variables, each a NUL-terminated "name(T)" (T a Python struct
//   letter); then records up to the last 4 bytes: u16 event id, the timestamp (version 2: u64 us;
//   version 1: u32 ms), the event's values packed without padding; the last 4 bytes are the
//   CRC-32 (zlib) of everything before them.
// Errors name file:offset. Variables the contract knows (Crazyflie log names) become its
// columns; every other variable is kept as an auxiliary channel named group_variable.
#include <zlib.h>

#include <cstdio>
#include <cstring>
#include <map>

#include "ident/flightlog/flight_import.h"
#include "ident/flightlog/streams.h"
#include "ident/import/stand_table.h"
#include "ident/io/progress.h"

namespace flt::flightlog {

namespace {

struct Var {
  std::string name;
  char type = 0;
  int size = 0;
};
struct EventType {
  uint16_t id = 0;
  std::string name;
  std::vector<Var> vars;
  int record_size = 0;  // values only
};

int TypeSize(char t) {
  switch (t) {
    case 'b': case 'B': case 'c': case '?': case 'x': return 1;
    case 'h': case 'H': case 'e': return 2;
    case 'i': case 'I': case 'l': case 'L': case 'f': return 4;
    case 'q': case 'Q': case 'd': return 8;
    default: return 0;
  }
}

double ReadValue(const unsigned char* p, char t) {
  auto le = [&](int n) {
    uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | p[i];
    return v;
  };
  switch (t) {
    case 'b': return static_cast<int8_t>(p[0]);
    case 'B': case 'c': case '?': case 'x': return p[0];
    case 'h': return static_cast<int16_t>(le(2));
    case 'H': return static_cast<double>(le(2));
    case 'i': case 'l': return static_cast<int32_t>(le(4));
    case 'I': case 'L': return static_cast<double>(le(4));
    case 'q': return static_cast<double>(static_cast<int64_t>(le(8)));
    case 'Q': return static_cast<double>(le(8));
    case 'f': {
      const uint32_t u = static_cast<uint32_t>(le(4));
      float f;
      std::memcpy(&f, &u, 4);
      return f;
    }
    case 'd': {
      const uint64_t u = le(8);
      double d;
      std::memcpy(&d, &u, 8);
      return d;
    }
    case 'e': {  // IEEE half
      const uint16_t h = static_cast<uint16_t>(le(2));
      const int e = (h >> 10) & 0x1f, m = h & 0x3ff;
      const double s = h & 0x8000 ? -1 : 1;
      if (e == 0) return s * std::ldexp(m, -24);
      if (e == 31) return m ? std::nan("") : s * INFINITY;
      return s * std::ldexp(m + 1024, e - 25);
    }
  }
  return std::nan("");
}

// Crazyflie log variables the contract knows: destination, scale to the contract's unit.
struct Known {
  const char* dest;
  double scale;  // 0: the PWM scale (1 / --pwm-full)
};
const std::map<std::string, Known>& KnownVariables() {
  static const std::map<std::string, Known> k = {
      {"acc.x", {"imu_ax", kStandardGravity}},   {"acc.y", {"imu_ay", kStandardGravity}},
      {"acc.z", {"imu_az", kStandardGravity}},   {"gyro.x", {"imu_wx", kDegToRad}},
      {"gyro.y", {"imu_wy", kDegToRad}},         {"gyro.z", {"imu_wz", kDegToRad}},
      {"motor.m1", {"u_m1", 0}},                 {"motor.m2", {"u_m2", 0}},
      {"motor.m3", {"u_m3", 0}},                 {"motor.m4", {"u_m4", 0}},
      {"pm.vbat", {"vbat", 1}},                  {"stateEstimate.x", {"x", 1}},
      {"stateEstimate.y", {"y", 1}},             {"stateEstimate.z", {"z", 1}},
      {"stateEstimate.vx", {"vx", 1}},           {"stateEstimate.vy", {"vy", 1}},
      {"stateEstimate.vz", {"vz", 1}},           {"stateEstimate.qw", {"qw", 1}},
      {"stateEstimate.qx", {"qx", 1}},           {"stateEstimate.qy", {"qy", 1}},
      {"stateEstimate.qz", {"qz", 1}},
  };
  return k;
}

}  // namespace

bool ImportCfUsd(std::string_view bytes, const std::string& source, const FlightImportOptions& opt, FlightImport* out,
                 std::string* error) {
  const auto* d = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t n = bytes.size();
  auto at = [&](size_t off) { return source + ":offset " + std::to_string(off) + ": "; };
  if (n < 1 + 2 + 2 + 4) {
    *error = at(0) + "a uSD log has at least 9 bytes, this has " + std::to_string(n);
    return false;
  }
  if (d[0] != 0xBC) {
    char b[96];
    std::snprintf(b, sizeof b, "magic byte 0x%02X, expected 0xBC (a Crazyflie uSD log)", d[0]);
    *error = at(0) + b;
    return false;
  }
  const size_t end = n - 4;  // the CRC follows
  {
    const uint32_t stored = d[end] | d[end + 1] << 8 | d[end + 2] << 16 | static_cast<uint32_t>(d[end + 3]) << 24;
    uint32_t crc = static_cast<uint32_t>(crc32(0L, Z_NULL, 0));
    for (size_t off = 0; off < end;) {  // zlib takes uInt lengths
      const size_t chunk = std::min<size_t>(end - off, 1u << 30);
      crc = static_cast<uint32_t>(crc32(crc, d + off, static_cast<uInt>(chunk)));
      off += chunk;
    }
    if (crc != stored) {
      char b[160];
      std::snprintf(b, sizeof b, "CRC-32 of the first %zu bytes is 0x%08X, the file says 0x%08X (corrupt or truncated)",
                    end, crc, stored);
      *error = at(end) + b;
      return false;
    }
  }
  size_t p = 1;
  auto u16 = [&](size_t off) { return static_cast<uint16_t>(d[off] | d[off + 1] << 8); };
  auto need = [&](size_t k, const char* what) {
    if (p + k > end) {
      *error = at(p) + "the header ends inside " + what;
      return false;
    }
    return true;
  };
  auto cstr = [&](std::string* s, const char* what) {
    const size_t q = p;
    while (p < end && d[p] != 0) ++p;
    if (p >= end) {
      *error = at(q) + what + " is not NUL-terminated before the end of the header";
      return false;
    }
    s->assign(reinterpret_cast<const char*>(d + q), p - q);
    ++p;
    return true;
  };
  const uint16_t version = u16(p);
  if (version != 1 && version != 2) {
    *error = at(p) + "version " + std::to_string(version) + " (this reader knows versions 1 and 2)";
    return false;
  }
  p += 2;
  const uint16_t ntypes = u16(p);
  p += 2;
  if (ntypes == 0) {
    *error = at(p - 2) + "no event types";
    return false;
  }
  std::map<uint16_t, EventType> types;
  std::vector<uint16_t> order;
  for (int e = 0; e < ntypes; ++e) {
    EventType et;
    const size_t start = p;
    if (!need(2, "an event type's id")) return false;
    et.id = u16(p);
    p += 2;
    if (!cstr(&et.name, "an event type's name")) return false;
    if (!need(2, "an event type's variable count")) return false;
    const uint16_t nv = u16(p);
    p += 2;
    for (int v = 0; v < nv; ++v) {
      const size_t vs = p;
      std::string spec;
      if (!cstr(&spec, "a variable")) return false;
      const size_t open = spec.rfind('(');
      if (open == std::string::npos || open == 0 || spec.size() != open + 3 || spec.back() != ')' ||
          TypeSize(spec[open + 1]) == 0) {
        *error = at(vs) + "variable '" + spec + "' is not name(T) with T a struct type letter (b B h H i I q Q f d e ?)";
        return false;
      }
      Var var{spec.substr(0, open), spec[open + 1], TypeSize(spec[open + 1])};
      et.record_size += var.size;
      et.vars.push_back(var);
    }
    if (types.count(et.id)) {
      *error = at(start) + "event type id " + std::to_string(et.id) + " is defined twice";
      return false;
    }
    order.push_back(et.id);
    types[et.id] = std::move(et);
  }
  const size_t ts_size = version == 2 ? 8 : 4;
  // The records.
  std::map<uint16_t, Stream> streams;
  for (uint16_t id : order) {
    streams[id].name = "event " + types[id].name;
    for (const auto& v : types[id].vars) streams[id].channels.push_back(v.name);
  }
  size_t records = 0;
  const double t_start = ProgressSeconds();
  std::vector<double> row;
  while (p < end) {
    const size_t start = p;
    if (p + 2 + ts_size > end) {
      *error = at(p) + "a record's header is cut off by the end of the data (" + std::to_string(end - p) + " bytes left)";
      return false;
    }
    const uint16_t id = u16(p);
    const auto it = types.find(id);
    if (it == types.end()) {
      *error = at(p) + "record of unknown event type id " + std::to_string(id);
      return false;
    }
    p += 2;
    uint64_t ts = 0;
    for (size_t i = 0; i < ts_size; ++i) ts |= static_cast<uint64_t>(d[p + i]) << (8 * i);
    p += ts_size;
    const EventType& et = it->second;
    if (p + et.record_size > end) {
      *error = at(start) + "record of event '" + et.name + "' is cut off by the end of the data";
      return false;
    }
    row.resize(et.vars.size());
    for (size_t v = 0; v < et.vars.size(); ++v) {
      row[v] = ReadValue(d + p, et.vars[v].type);
      p += et.vars[v].size;
    }
    const double t = version == 2 ? ts * 1e-6 : ts * 1e-3;
    Stream& s = streams[id];
    if (!s.t.empty() && t < s.t.back()) {
      *error = at(start) + "timestamp goes backwards in event '" + et.name + "'";
      return false;
    }
    s.add_row(t, row);
    ++records;
    if (opt.progress && (records & 0xffff) == 0 && opt.progress->due())
      opt.progress->Show(ReadProgressLine(records, p, n, ProgressSeconds() - t_start));
  }
  if (opt.progress) opt.progress->Finish();
  // The base stream: the event that logs the motors (else the one with the most records).
  std::vector<Stream> list;
  size_t base = 0, best = 0;
  for (uint16_t id : order) {
    Stream& s = streams[id];
    bool motors = false;
    for (const auto& c : s.channels) motors |= c.rfind("motor.", 0) == 0;
    const size_t score = s.t.size() + (motors ? n : 0);
    if (score > best) best = score, base = list.size();
    list.push_back(std::move(s));
  }
  std::vector<double> t;
  std::vector<std::string> names;
  std::vector<std::vector<double>> cols;
  MergeReport rep;
  if (!MergeStreams(list, base, &t, &names, &cols, &rep, error)) {
    *error = source + ": " + *error;
    return false;
  }
  CsvTable& o = out->log;
  o.add_column("t", t);
  std::vector<std::string> conv;
  std::map<std::string, std::vector<double>> known;
  const auto& kv = KnownVariables();
  for (size_t c = 0; c < names.size(); ++c) {
    const auto k = kv.find(names[c]);
    if (k == kv.end()) continue;
    const double s = k->second.scale == 0 ? 1 / opt.pwm_full : k->second.scale;
    std::vector<double> v = cols[c];
    for (double& x : v) x *= s;
    known[k->second.dest] = std::move(v);
    char b[160];
    std::snprintf(b, sizeof b, "%s <- %s * %.10g", k->second.dest, names[c].c_str(), s);
    conv.push_back(b);
  }
  if (known.count("qw") && known.count("qx") && known.count("qy") && known.count("qz"))
    for (size_t r = 0; r < t.size(); ++r) {
      const Eigen::Quaterniond q = QuatToOurs(WorldFrame::kZUp, BodyFrame::kFlu,
                                              Eigen::Quaterniond(known["qw"][r], known["qx"][r], known["qy"][r], known["qz"][r]));
      known["qw"][r] = q.w(), known["qx"][r] = q.x(), known["qy"][r] = q.y(), known["qz"][r] = q.z();
    }
  for (const char* c : {"x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "u_m1", "u_m2", "u_m3", "u_m4", "vbat",
                        "imu_ax", "imu_ay", "imu_az", "imu_wx", "imu_wy", "imu_wz"})
    if (known.count(c)) o.add_column(c, known[c]);
  for (size_t c = 0; c < names.size(); ++c)
    if (!kv.count(names[c])) {
      std::string nm = SanitizeName(names[c]);
      while (o.has(nm)) nm += "_";
      o.add_column(nm, cols[c]);
    }
  o.line_of_row.assign(t.size(), 0);
  auto& cm = out->comments;
  cm.push_back("imported from " + source + " by float-ident import-flight cfusd (Crazyflie uSD log, version " +
               std::to_string(version) + ", " + std::to_string(records) + " records, CRC-32 checked)");
  for (const auto& note : rep.notes) cm.push_back(note);
  if (rep.kept_rows < rep.base_rows)
    cm.push_back(std::to_string(rep.base_rows - rep.kept_rows) +
                 " rows of the command stream lie outside the span every event covers and are left out");
  std::string cv = "conversions:";
  for (const auto& c : conv) cv += " " + c + ";";
  cm.push_back(cv + " acc in g, gyro in deg/s, motor PWM 0-65535, body frame FLU (the Crazyflie's)");
  out->latency_how = "the log has no state";
  return true;
}

}  // namespace flt::flightlog
