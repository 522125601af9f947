#pragma once
// Small writers of the binary flight-log formats the importers read, for the tests: a PX4
// ULog (docs.px4.io "ULog File Format") and a Crazyflie uSD log (crazyflie-arpl-usd/SOURCE.md).
// They write what the specifications say, byte by byte, so a test can put known values in.
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace flt::test {

inline void PutLe(std::string* s, uint64_t v, int n) {
  for (int i = 0; i < n; ++i) s->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
inline void PutF32(std::string* s, float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  PutLe(s, u, 4);
}
inline void PutF64(std::string* s, double d) {
  uint64_t u;
  std::memcpy(&u, &d, 8);
  PutLe(s, u, 8);
}

class UlogWriter {
 public:
  explicit UlogWriter(uint64_t start_us = 1000, bool flag_bits = true) {
    const unsigned char magic[7] = {0x55, 0x4c, 0x6f, 0x67, 0x01, 0x12, 0x35};
    bytes_.assign(reinterpret_cast<const char*>(magic), 7);
    bytes_.push_back(1);  // version
    PutLe(&bytes_, start_us, 8);
    if (flag_bits) {
      std::string b(40, '\0');
      Message('B', b);
    }
  }
  void Message(char type, const std::string& payload) {
    PutLe(&bytes_, payload.size(), 2);
    bytes_.push_back(type);
    bytes_ += payload;
  }
  void Format(const std::string& fmt) { Message('F', fmt); }
  void Info(const std::string& key, const std::string& value) {
    std::string p;
    const std::string k = "char[" + std::to_string(value.size()) + "] " + key;
    p.push_back(static_cast<char>(k.size()));
    p += k + value;
    Message('I', p);
  }
  void Subscribe(uint16_t msg_id, const std::string& topic, uint8_t multi_id = 0) {
    std::string p;
    p.push_back(static_cast<char>(multi_id));
    PutLe(&p, msg_id, 2);
    p += topic;
    Message('A', p);
  }
  // payload: the topic's fields packed, timestamp first.
  void Data(uint16_t msg_id, const std::string& payload) {
    std::string p;
    PutLe(&p, msg_id, 2);
    p += payload;
    Message('D', p);
  }
  void Dropout(uint16_t ms) {
    std::string p;
    PutLe(&p, ms, 2);
    Message('O', p);
  }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
};

struct UsdVar {
  std::string name;
  char type;
};
struct UsdEvent {
  uint16_t id;
  std::string name;
  std::vector<UsdVar> vars;
};

class UsdWriter {
 public:
  UsdWriter(uint16_t version, const std::vector<UsdEvent>& events) : version_(version), events_(events) {
    bytes_.push_back(static_cast<char>(0xBC));
    PutLe(&bytes_, version, 2);
    PutLe(&bytes_, events.size(), 2);
    for (const auto& e : events) {
      PutLe(&bytes_, e.id, 2);
      bytes_ += e.name;
      bytes_.push_back('\0');
      PutLe(&bytes_, e.vars.size(), 2);
      for (const auto& v : e.vars) {
        bytes_ += v.name + "(" + v.type + ")";
        bytes_.push_back('\0');
      }
    }
  }
  // timestamp: us (version 2) or ms (version 1); values in the event's variable order.
  void Record(uint16_t id, uint64_t timestamp, const std::vector<double>& values) {
    PutLe(&bytes_, id, 2);
    PutLe(&bytes_, timestamp, version_ == 2 ? 8 : 4);
    const UsdEvent* e = nullptr;
    for (const auto& x : events_)
      if (x.id == id) e = &x;
    for (size_t i = 0; i < values.size() && e; ++i) {
      const char t = e->vars[i].type;
      if (t == 'f') PutF32(&bytes_, static_cast<float>(values[i]));
      else if (t == 'd') PutF64(&bytes_, values[i]);
      else if (t == 'I' || t == 'i') PutLe(&bytes_, static_cast<uint64_t>(static_cast<int64_t>(values[i])), 4);
      else if (t == 'H' || t == 'h') PutLe(&bytes_, static_cast<uint64_t>(static_cast<int64_t>(values[i])), 2);
      else PutLe(&bytes_, static_cast<uint64_t>(static_cast<int64_t>(values[i])), 1);
    }
  }
  // The file: everything so far and its CRC-32 (zlib).
  std::string Finish() const {
    std::string out = bytes_;
    const uint32_t crc = static_cast<uint32_t>(
        crc32(0L, reinterpret_cast<const Bytef*>(out.data()), static_cast<uInt>(out.size())));
    PutLe(&out, crc, 4);
    return out;
  }

 private:
  uint16_t version_;
  std::vector<UsdEvent> events_;
  std::string bytes_;
};

}  // namespace flt::test
