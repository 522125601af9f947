#pragma once
// PX4 ULog reader, from the published file-format specification (docs.px4.io, "ULog File
// Format"): a 16-byte header (magic "ULog" 01 12 35, version, start time in us), then messages
// {u16 size, u8 type, payload}: 'B' flag bits (an incompatible flag other than "data appended"
// is refused; appended data is followed to its offsets), 'F' formats ("name:type field;..."
// with arrays type[n], nested formats and _padding fields), 'I'/'M' info, 'P'/'Q' parameters,
// 'A' subscriptions (multi_id, msg_id, topic), 'R' unsubscriptions, 'D' data (u16 msg_id, the
// topic's fields packed, trailing padding left out), 'L'/'C' log strings, 'S' sync, 'O'
// dropouts. Unknown message types are skipped, as the specification asks.
//
// Only the topics asked for are decoded: every numeric field flattened ("q[0]", "xyz[2]",
// "nested.field"), with the topic's "timestamp" (us). A message cut off by the end of the file
// (a log whose writer stopped) ends the read with a note; anything malformed before that is an
// error naming file:offset.
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace flt {
class Progress;
}

namespace flt::flightlog {

struct UlogTopic {
  std::string name;
  int multi_id = 0;
  std::vector<std::string> fields;           // numeric fields, flattened
  std::vector<uint64_t> timestamp_us;        // per message
  std::vector<std::vector<double>> values;   // [field][message]
  int field(const std::string& name) const;  // index or -1
};

struct UlogFile {
  int version = 0;
  uint64_t start_us = 0;
  std::map<std::string, std::string> info;  // string-valued 'I' messages (sys_name, ver_hw, ...)
  std::vector<UlogTopic> topics;            // the wanted topics, each instance
  int dropouts = 0;
  double dropout_s = 0;
  std::vector<std::string> notes;
  const UlogTopic* find(const std::string& name, int multi_id = 0) const;
};

bool ReadUlog(std::string_view bytes, const std::string& source, const std::set<std::string>& wanted, Progress* progress,
              UlogFile* out, std::string* error);

}  // namespace flt::flightlog
