#include "runtime/io/px4/px4_msgs.h"

#include <cstring>
#include <type_traits>

namespace flt::px4 {
namespace {

// XCDR1 little-endian writer: alignment counted from the end of the encapsulation header.
class Writer {
 public:
  Writer(uint8_t* buf, size_t cap) : buf_(buf), cap_(cap) {
    if (cap_ < kEncapsulationBytes) {
      ok_ = false;
      return;
    }
    const uint8_t header[4] = {0x00, 0x01, 0x00, 0x00};  // CDR_LE, no options
    std::memcpy(buf_, header, 4);
    pos_ = 4;
  }
  template <typename T>
  void Put(T v) {
    Align(sizeof(T));
    if (!ok_ || pos_ + sizeof(T) > cap_) {
      ok_ = false;
      return;
    }
    std::memcpy(buf_ + pos_, &v, sizeof(T));  // host is little-endian (static_assert below)
    pos_ += sizeof(T);
  }
  void PutBool(bool b) { Put<uint8_t>(b ? 1 : 0); }
  template <typename T, size_t N>
  void PutArray(const std::array<T, N>& a) {
    for (const T& v : a) Put(v);
  }
  size_t Done() const { return ok_ ? pos_ : 0; }

 private:
  void Align(size_t n) {
    while (ok_ && (pos_ - kEncapsulationBytes) % n != 0) {
      if (pos_ >= cap_) {
        ok_ = false;
        return;
      }
      buf_[pos_++] = 0;
    }
  }
  uint8_t* buf_;
  size_t cap_, pos_ = 0;
  bool ok_ = true;
};

class Reader {
 public:
  Reader(const uint8_t* buf, size_t len) : buf_(buf), len_(len) {
    // CDR_LE (0x0001) only: PX4's agent and Fast-DDS on little-endian hosts write it. A
    // big-endian sender (CDR_BE, 0x0000) is refused rather than misread.
    ok_ = buf_ != nullptr && len_ >= kEncapsulationBytes && buf_[0] == 0x00 && buf_[1] == 0x01;
    pos_ = kEncapsulationBytes;
  }
  template <typename T>
  T Get() {
    while (ok_ && (pos_ - kEncapsulationBytes) % sizeof(T) != 0) ++pos_;
    T v{};
    if (!ok_ || pos_ + sizeof(T) > len_) {
      ok_ = false;
      return v;
    }
    std::memcpy(&v, buf_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  bool GetBool() { return Get<uint8_t>() != 0; }
  template <typename T, size_t N>
  void GetArray(std::array<T, N>* a) {
    for (T& v : *a) v = Get<T>();
  }
  bool ok() const { return ok_; }

 private:
  const uint8_t* buf_;
  size_t len_, pos_ = 0;
  bool ok_ = true;
};

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the CDR codec assumes a little-endian host");

}  // namespace

bool ParsePx4Version(const char* s, Px4Version* out) {
  if (s == nullptr) return false;
  if (s[0] == 'v') ++s;
  if (std::strcmp(s, "1.15") == 0) *out = Px4Version::kV1_15;
  else if (std::strcmp(s, "1.16") == 0) *out = Px4Version::kV1_16;
  else return false;
  return true;
}

const char* ToString(Px4Version v) { return v == Px4Version::kV1_15 ? "v1.15" : "v1.16"; }

TopicNames VehicleStatusTopic(Px4Version v) {
  // v1.16 versions its messages; a topic whose message is at version N > 0 gets "_vN".
  return v == Px4Version::kV1_15
             ? TopicNames{"rt/fmu/out/vehicle_status", "px4_msgs::msg::dds_::VehicleStatus_"}
             : TopicNames{"rt/fmu/out/vehicle_status_v1", "px4_msgs::msg::dds_::VehicleStatus_"};
}

size_t VehicleStatusSize(Px4Version v) {
  return kEncapsulationBytes + (v == Px4Version::kV1_15 ? 82 : 80);
}

size_t Encode(const OffboardControlMode& m, uint8_t* buf, size_t cap) noexcept {
  Writer w(buf, cap);
  w.Put(m.timestamp);
  w.PutBool(m.position);
  w.PutBool(m.velocity);
  w.PutBool(m.acceleration);
  w.PutBool(m.attitude);
  w.PutBool(m.body_rate);
  w.PutBool(m.thrust_and_torque);
  w.PutBool(m.direct_actuator);
  return w.Done();
}

bool Decode(const uint8_t* buf, size_t len, OffboardControlMode* m) noexcept {
  Reader r(buf, len);
  OffboardControlMode o;
  o.timestamp = r.Get<uint64_t>();
  o.position = r.GetBool();
  o.velocity = r.GetBool();
  o.acceleration = r.GetBool();
  o.attitude = r.GetBool();
  o.body_rate = r.GetBool();
  o.thrust_and_torque = r.GetBool();
  o.direct_actuator = r.GetBool();
  if (!r.ok()) return false;
  *m = o;
  return true;
}

size_t Encode(const VehicleCommand& m, uint8_t* buf, size_t cap, Px4CommandLayout layout) noexcept {
  Writer w(buf, cap);
  w.Put(m.timestamp);
  w.Put(m.param1);
  w.Put(m.param2);
  w.Put(m.param3);
  w.Put(m.param4);
  w.Put(m.param5);
  w.Put(m.param6);
  w.Put(m.param7);
  w.Put(m.command);
  w.Put(m.target_system);
  w.Put(m.target_component);
  w.Put(m.source_system);
  if (layout == Px4CommandLayout::kSourceComponentU16) w.Put(m.source_component);
  else w.Put(static_cast<uint8_t>(m.source_component));
  w.Put(m.confirmation);
  w.PutBool(m.from_external);
  return w.Done();
}

bool Decode(const uint8_t* buf, size_t len, VehicleCommand* m, Px4CommandLayout layout) noexcept {
  Reader r(buf, len);
  VehicleCommand c;
  c.timestamp = r.Get<uint64_t>();
  c.param1 = r.Get<float>();
  c.param2 = r.Get<float>();
  c.param3 = r.Get<float>();
  c.param4 = r.Get<float>();
  c.param5 = r.Get<double>();
  c.param6 = r.Get<double>();
  c.param7 = r.Get<float>();
  c.command = r.Get<uint32_t>();
  c.target_system = r.Get<uint8_t>();
  c.target_component = r.Get<uint8_t>();
  c.source_system = r.Get<uint8_t>();
  c.source_component = layout == Px4CommandLayout::kSourceComponentU16 ? r.Get<uint16_t>()
                                                                       : r.Get<uint8_t>();
  c.confirmation = r.Get<uint8_t>();
  c.from_external = r.GetBool();
  if (!r.ok()) return false;
  *m = c;
  return true;
}

size_t Encode(const ActuatorMotors& m, uint8_t* buf, size_t cap) noexcept {
  Writer w(buf, cap);
  w.Put(m.timestamp);
  w.Put(m.timestamp_sample);
  w.Put(m.reversible_flags);
  w.PutArray(m.control);
  return w.Done();
}

bool Decode(const uint8_t* buf, size_t len, ActuatorMotors* m) noexcept {
  Reader r(buf, len);
  ActuatorMotors a;
  a.timestamp = r.Get<uint64_t>();
  a.timestamp_sample = r.Get<uint64_t>();
  a.reversible_flags = r.Get<uint16_t>();
  r.GetArray(&a.control);
  if (!r.ok()) return false;
  *m = a;
  return true;
}

size_t Encode(const ActuatorServos& m, uint8_t* buf, size_t cap) noexcept {
  Writer w(buf, cap);
  w.Put(m.timestamp);
  w.Put(m.timestamp_sample);
  w.PutArray(m.control);
  return w.Done();
}

bool Decode(const uint8_t* buf, size_t len, ActuatorServos* m) noexcept {
  Reader r(buf, len);
  ActuatorServos a;
  a.timestamp = r.Get<uint64_t>();
  a.timestamp_sample = r.Get<uint64_t>();
  r.GetArray(&a.control);
  if (!r.ok()) return false;
  *m = a;
  return true;
}

size_t Encode(const VehicleThrustSetpoint& m, uint8_t* buf, size_t cap) noexcept {
  Writer w(buf, cap);
  w.Put(m.timestamp);
  w.Put(m.timestamp_sample);
  w.PutArray(m.xyz);
  return w.Done();
}

bool Decode(const uint8_t* buf, size_t len, VehicleThrustSetpoint* m) noexcept {
  Reader r(buf, len);
  VehicleThrustSetpoint a;
  a.timestamp = r.Get<uint64_t>();
  a.timestamp_sample = r.Get<uint64_t>();
  r.GetArray(&a.xyz);
  if (!r.ok()) return false;
  *m = a;
  return true;
}

size_t Encode(const VehicleOdometry& m, uint8_t* buf, size_t cap) noexcept {
  Writer w(buf, cap);
  w.Put(m.timestamp);
  w.Put(m.timestamp_sample);
  w.Put(m.pose_frame);
  w.PutArray(m.position);
  w.PutArray(m.q);
  w.Put(m.velocity_frame);
  w.PutArray(m.velocity);
  w.PutArray(m.angular_velocity);
  w.PutArray(m.position_variance);
  w.PutArray(m.orientation_variance);
  w.PutArray(m.velocity_variance);
  w.Put(m.reset_counter);
  w.Put(m.quality);
  return w.Done();
}

bool Decode(const uint8_t* buf, size_t len, VehicleOdometry* m) noexcept {
  Reader r(buf, len);
  VehicleOdometry o;
  o.timestamp = r.Get<uint64_t>();
  o.timestamp_sample = r.Get<uint64_t>();
  o.pose_frame = r.Get<uint8_t>();
  r.GetArray(&o.position);
  r.GetArray(&o.q);
  o.velocity_frame = r.Get<uint8_t>();
  r.GetArray(&o.velocity);
  r.GetArray(&o.angular_velocity);
  r.GetArray(&o.position_variance);
  r.GetArray(&o.orientation_variance);
  r.GetArray(&o.velocity_variance);
  o.reset_counter = r.Get<uint8_t>();
  o.quality = r.Get<int8_t>();
  if (!r.ok()) return false;
  *m = o;
  return true;
}

// Both directions walk the fields in .msg order through one template, so the two cannot drift.
template <typename Io, typename S>
void VehicleStatusFields(Io& io, S& m, Px4Version v) {
  io(m.timestamp), io(m.armed_time), io(m.takeoff_time);
  io(m.arming_state), io(m.latest_arming_reason), io(m.latest_disarming_reason);
  io(m.nav_state_timestamp);
  io(m.nav_state_user_intention), io(m.nav_state), io(m.executor_in_charge);
  io(m.valid_nav_states_mask), io(m.can_set_nav_states_mask);
  io(m.failure_detector_status), io(m.hil_state), io(m.vehicle_type);
  io(m.failsafe), io(m.failsafe_and_user_took_over), io(m.failsafe_defer_state);
  io(m.gcs_connection_lost), io(m.gcs_connection_lost_counter), io(m.high_latency_data_link_lost);
  io(m.is_vtol), io(m.is_vtol_tailsitter), io(m.in_transition_mode), io(m.in_transition_to_fw);
  io(m.system_type), io(m.system_id), io(m.component_id);
  io(m.safety_button_available), io(m.safety_off), io(m.power_input_valid), io(m.usb_connected);
  io(m.open_drone_id_system_present), io(m.open_drone_id_system_healthy);
  io(m.parachute_system_present), io(m.parachute_system_healthy);
  if (v == Px4Version::kV1_15) io(m.avoidance_system_required), io(m.avoidance_system_valid);
  io(m.rc_calibration_in_progress), io(m.calibration_enabled), io(m.pre_flight_checks_pass);
}

Px4Version VehicleStatusVersionOfLength(size_t len) {
  return len >= kEncapsulationBytes + 82 ? Px4Version::kV1_15 : Px4Version::kV1_16;
}

size_t Encode(const VehicleStatus& m, Px4Version v, uint8_t* buf, size_t cap) noexcept {
  Writer w(buf, cap);
  auto put = [&w](auto x) {
    if constexpr (std::is_same_v<decltype(x), bool>) w.PutBool(x);
    else w.Put(x);
  };
  VehicleStatusFields(put, m, v);
  return w.Done();
}

bool Decode(const uint8_t* buf, size_t len, VehicleStatus* m) noexcept {
  Reader r(buf, len);
  VehicleStatus s;
  auto get = [&r](auto& x) {
    using T = std::remove_reference_t<decltype(x)>;
    if constexpr (std::is_same_v<T, bool>) x = r.GetBool();
    else x = r.Get<T>();
  };
  VehicleStatusFields(get, s, VehicleStatusVersionOfLength(len));
  if (!r.ok()) return false;
  *m = s;
  return true;
}

}  // namespace flt::px4
