#include "runtime/io/px4/px4_dds.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <semaphore.h>
#include <time.h>

#include <cerrno>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <thread>
#include <vector>

#include "runtime/io/px4/px4_frames.h"

namespace flt::px4 {

uint64_t MonotonicUs() noexcept {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                   std::chrono::steady_clock::now().time_since_epoch())
                                   .count());
}

namespace {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastrtps::rtps;

// One size for the status type on every topic and release (a participant registers the type
// once for both status topics), with room for a sender that pads the payload to 4 bytes.
constexpr size_t kStatusTypeSize = kEncapsulationBytes + 82 + 4;

// One message type on the wire: our codec (px4_msgs.cc) behind Fast-DDS's TopicDataType.
template <typename T>
class PxType : public dds::TopicDataType {
 public:
  PxType(const char* name, size_t max_size, Px4Version version) : version_(version) {
    setName(name);
    m_typeSize = static_cast<uint32_t>(max_size);
    m_isGetKeyDefined = false;
  }
  bool serialize(void* data, rtps::SerializedPayload_t* payload) override {
    const size_t n = EncodeOne(*static_cast<const T*>(data), payload->data, payload->max_size);
    if (n == 0) return false;
    payload->length = static_cast<uint32_t>(n);
    payload->encapsulation = CDR_LE;
    return true;
  }
  bool deserialize(rtps::SerializedPayload_t* payload, void* data) override {
    return Decode(payload->data, payload->length, static_cast<T*>(data));
  }
  std::function<uint32_t()> getSerializedSizeProvider(void*) override {
    const uint32_t n = m_typeSize;
    return [n] { return n; };
  }
  void* createData() override { return new T(); }
  void deleteData(void* data) override { delete static_cast<T*>(data); }
  bool getKey(void*, rtps::InstanceHandle_t*, bool) override { return false; }

 private:
  size_t EncodeOne(const T& m, uint8_t* buf, size_t cap) const {
    if constexpr (std::is_same_v<T, VehicleStatus>) return Encode(m, version_, buf, cap);
    else return Encode(m, buf, cap);
  }
  Px4Version version_;
};

// The newest sample of a topic, filled on a Fast-DDS thread, copied out by Poll.
template <typename T>
struct Slot {
  std::mutex mu;
  T value{};
  bool fresh = false;
  uint64_t received_us = 0, count = 0;
  std::atomic<uint64_t> last_us{0};  // received_us, readable without the lock
  std::atomic<bool> fresh_flag{false};  // `fresh`, readable without the lock
  void Store(const T& v) {
    std::lock_guard<std::mutex> g(mu);
    value = v;
    fresh = true;
    fresh_flag.store(true);
    received_us = MonotonicUs();
    last_us.store(received_us);
    ++count;
  }
  bool Take(T* out, uint64_t* received = nullptr, uint64_t* n = nullptr) {
    std::lock_guard<std::mutex> g(mu);
    if (!fresh) return false;
    *out = value;
    if (received) *received = received_us;
    if (n) *n = count;
    fresh = false;
    fresh_flag.store(false);
    return true;
  }
};

struct CommandQueue {
  std::mutex mu;
  VehicleCommand q[16];
  size_t head = 0, size = 0;
  void Push(const VehicleCommand& c) {
    std::lock_guard<std::mutex> g(mu);
    if (size == 16) {
      head = (head + 1) % 16;
      --size;
    }
    q[(head + size) % 16] = c;
    ++size;
  }
  bool Pop(VehicleCommand* c) {
    std::lock_guard<std::mutex> g(mu);
    if (size == 0) return false;
    *c = q[head];
    head = (head + 1) % 16;
    --size;
    return true;
  }
};

template <typename T>
class ReaderListener : public dds::DataReaderListener {
 public:
  using Sink = std::function<void(const T&)>;  // set once; calling it does not allocate
  explicit ReaderListener(Sink sink) : sink_(std::move(sink)) {}
  void on_data_available(dds::DataReader* reader) override {
    T msg;
    dds::SampleInfo info;
    while (reader->take_next_sample(&msg, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      // The writer numbers its samples 1, 2, ...: a gap is samples lost on the way (best effort)
      // or overwritten in the one-deep history before this thread took them.
      const uint64_t seq = info.sample_identity.sequence_number().to64long();
      if (info.publication_handle == writer_ && seq > last_seq_ && last_seq_ != 0)
        lost.fetch_add(seq - last_seq_ - 1);
      writer_ = info.publication_handle;
      last_seq_ = seq;
      delivered.fetch_add(1);
      sink_(msg);
    }
  }
  void on_subscription_matched(dds::DataReader*, const dds::SubscriptionMatchedStatus& s) override {
    matched.store(s.current_count);
  }
  std::atomic<int> matched{0};
  std::atomic<uint64_t> delivered{0}, lost{0};

 private:
  Sink sink_;
  dds::InstanceHandle_t writer_;  // the writer of the last sample (a new writer restarts at 1)
  uint64_t last_seq_ = 0;
};

class WriterListener : public dds::DataWriterListener {
 public:
  void on_publication_matched(dds::DataWriter*, const dds::PublicationMatchedStatus& s) override {
    matched.store(s.current_count);
  }
  std::atomic<int> matched{0};
};

// A participant on loopback with its topics, readers and writers; deletes them in order.
class Node {
 public:
  ~Node() {
    if (!participant_) return;
    for (auto& w : writers_) publisher_->delete_datawriter(w.writer);
    for (auto& r : readers_) subscriber_->delete_datareader(r.reader);
    if (publisher_) participant_->delete_publisher(publisher_);
    if (subscriber_) participant_->delete_subscriber(subscriber_);
    for (dds::Topic* t : topics_) participant_->delete_topic(t);
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }

  bool Open(int domain, const std::string& name, std::string* error) {
    if (domain < 0 || domain > 232) {
      *error = "DDS domain id " + std::to_string(domain) + " out of range 0..232";
      return false;
    }
    dds::DomainParticipantQos pq;
    pq.name(name);
    pq.transport().use_builtin_transports = false;
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->interfaceWhiteList.push_back("127.0.0.1");
    // Unicast discovery reaches the participants whose ids lie within this range of each
    // initial peer (Fast-DDS default 4): on a companion with the agent, ROS 2 nodes and tools,
    // or a process that has made several participants, the fifth would never be found.
    udp->maxInitialPeersRange = 32;
    pq.transport().user_transports.push_back(udp);
    rtps::Locator_t lo;
    lo.kind = LOCATOR_KIND_UDPv4;
    rtps::IPLocator::setIPv4(lo, "127.0.0.1");
    // Unicast only, on 127.0.0.1 (port 0: the RTPS well-known port of the domain and
    // participant); no multicast locators at all; the initial peer finds the other side.
    auto& b = pq.wire_protocol().builtin;
    b.metatrafficUnicastLocatorList.clear();
    b.metatrafficUnicastLocatorList.push_back(lo);
    b.metatrafficMulticastLocatorList.clear();
    b.initialPeersList.clear();
    b.initialPeersList.push_back(lo);
    pq.wire_protocol().default_unicast_locator_list.clear();
    pq.wire_protocol().default_unicast_locator_list.push_back(lo);
    pq.wire_protocol().default_multicast_locator_list.clear();
    // A vanished peer unmatches after 3 s (Fast-DDS default lease: 20 s).
    b.discovery_config.leaseDuration = eprosima::fastrtps::Duration_t(3, 0);
    b.discovery_config.leaseDuration_announcementperiod = eprosima::fastrtps::Duration_t(1, 0);
    participant_ = dds::DomainParticipantFactory::get_instance()->create_participant(
        static_cast<dds::DomainId_t>(domain), pq);
    if (!participant_) {
      *error = "cannot create the DDS participant on domain " + std::to_string(domain) +
               " (loopback UDP 127.0.0.1)";
      return false;
    }
    publisher_ = participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
    subscriber_ = participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
    if (!publisher_ || !subscriber_) {
      *error = "cannot create the DDS publisher/subscriber";
      return false;
    }
    return true;
  }

  template <typename T>
  dds::DataWriter* AddWriter(const TopicNames& n, size_t size, Px4Version v, bool reliable,
                             WriterListener* listener, std::string* error) {
    dds::Topic* t = MakeTopic<T>(n, size, v, error);
    if (!t) return nullptr;
    dds::DataWriterQos q = dds::DATAWRITER_QOS_DEFAULT;
    q.reliability().kind = reliable ? dds::RELIABLE_RELIABILITY_QOS : dds::BEST_EFFORT_RELIABILITY_QOS;
    q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
    q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = reliable ? 8 : 1;
    q.data_sharing().off();
    q.endpoint().history_memory_policy = rtps::PREALLOCATED_MEMORY_MODE;
    dds::DataWriter* w = publisher_->create_datawriter(t, q, listener);
    if (!w) *error = std::string("cannot create the DDS writer for ") + n.topic;
    else writers_.push_back({w});
    return w;
  }

  template <typename T>
  dds::DataReader* AddReader(const TopicNames& n, size_t size, Px4Version v,
                             dds::DataReaderListener* listener, int depth, std::string* error) {
    dds::Topic* t = MakeTopic<T>(n, size, v, error);
    if (!t) return nullptr;
    dds::DataReaderQos q = dds::DATAREADER_QOS_DEFAULT;
    q.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;  // matches any writer
    q.durability().kind = dds::VOLATILE_DURABILITY_QOS;
    q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = depth;
    q.data_sharing().off();
    q.endpoint().history_memory_policy = rtps::PREALLOCATED_MEMORY_MODE;
    dds::DataReader* r = subscriber_->create_datareader(t, q, listener);
    if (!r) *error = std::string("cannot create the DDS reader for ") + n.topic;
    else readers_.push_back({r});
    return r;
  }

 private:
  template <typename T>
  dds::Topic* MakeTopic(const TopicNames& n, size_t size, Px4Version v, std::string* error) {
    dds::TypeSupport ts(new PxType<T>(n.type, size, v));
    if (ts.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      *error = std::string("cannot register the DDS type ") + n.type;
      return nullptr;
    }
    dds::Topic* t = participant_->create_topic(n.topic, n.type, dds::TOPIC_QOS_DEFAULT);
    if (!t) *error = std::string("cannot create the DDS topic ") + n.topic;
    else topics_.push_back(t);
    return t;
  }
  struct W {
    dds::DataWriter* writer;
  };
  struct R {
    dds::DataReader* reader;
  };
  dds::DomainParticipant* participant_ = nullptr;
  dds::Publisher* publisher_ = nullptr;
  dds::Subscriber* subscriber_ = nullptr;
  std::vector<dds::Topic*> topics_;
  std::vector<W> writers_;
  std::vector<R> readers_;
};

template <typename T>
std::function<void(const T&)> StoreInto(Slot<T>* s) {
  return [s](const T& m) { s->Store(m); };
}
template <typename T>
using SlotListener = ReaderListener<T>;

// What the loop publishes, handed to a writer thread: Fast-DDS's DataWriter::write allocates
// (measured: one allocation per write on 2.9.1), the 100 Hz loop must not. The loop's calls
// copy into a slot under a mutex and notify; the newest heartbeat and actuator pair win,
// commands queue (8; a full queue refuses the command, the loop repeats it).
class Outbox {
 public:
  Outbox(dds::DataWriter* hb, dds::DataWriter* cmd, dds::DataWriter* mo, dds::DataWriter* se, dds::DataWriter* thr)
      : hb_w_(hb), cmd_w_(cmd), mo_w_(mo), se_w_(se), thr_w_(thr), thread_([this] { Run(); }) {}
  ~Outbox() {
    {
      std::lock_guard<std::mutex> g(mu_);
      stop_ = true;
    }
    cv_.notify_one();
    thread_.join();
  }
  bool Heartbeat(const OffboardControlMode& m) noexcept {
    {
      std::lock_guard<std::mutex> g(mu_);
      hb_ = m;
      hb_pending_ = true;
    }
    cv_.notify_one();
    return true;
  }
  bool Actuators(const ActuatorMotors& mo, const ActuatorServos& se) noexcept {
    {
      std::lock_guard<std::mutex> g(mu_);
      mo_ = mo;
      se_ = se;
      act_pending_ = true;
    }
    cv_.notify_one();
    return true;
  }
  bool Command(const VehicleCommand& c) noexcept {
    {
      std::lock_guard<std::mutex> g(mu_);
      if (n_cmd_ == kCmds) return false;
      cmd_[n_cmd_++] = c;
    }
    cv_.notify_one();
    return true;
  }

 private:
  static constexpr int kCmds = 8;
  void Run() {
    std::unique_lock<std::mutex> lk(mu_);
    while (true) {
      cv_.wait(lk, [this] { return stop_ || hb_pending_ || act_pending_ || n_cmd_ > 0; });
      if (stop_) return;
      OffboardControlMode hb = hb_;
      ActuatorMotors mo = mo_;
      ActuatorServos se = se_;
      VehicleCommand cmds[kCmds];
      const int n = n_cmd_;
      for (int i = 0; i < n; ++i) cmds[i] = cmd_[i];
      const bool do_hb = hb_pending_, do_act = act_pending_;
      hb_pending_ = act_pending_ = false;
      n_cmd_ = 0;
      lk.unlock();
      if (do_act) {  // actuators first: they are what the vehicle waits for
        mo_w_->write(&mo);
        se_w_->write(&se);
        VehicleThrustSetpoint th = CollectiveOf(mo);
        thr_w_->write(&th);
      }
      if (do_hb) hb_w_->write(&hb);
      for (int i = 0; i < n; ++i) cmd_w_->write(&cmds[i]);
      lk.lock();
    }
  }
  // The mean of the motors' commands (the rotors that are on), up along -z.
  static VehicleThrustSetpoint CollectiveOf(const ActuatorMotors& mo) {
    VehicleThrustSetpoint th;
    th.timestamp = mo.timestamp;
    th.timestamp_sample = mo.timestamp_sample;
    float sum = 0;
    int n = 0;
    for (float c : mo.control)
      if (std::isfinite(c)) sum += c, ++n;
    th.xyz[2] = n > 0 ? -sum / static_cast<float>(n) : 0.0f;
    return th;
  }
  dds::DataWriter *hb_w_, *cmd_w_, *mo_w_, *se_w_, *thr_w_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false, hb_pending_ = false, act_pending_ = false;
  OffboardControlMode hb_;
  ActuatorMotors mo_;
  ActuatorServos se_;
  VehicleCommand cmd_[kCmds];
  int n_cmd_ = 0;
  std::thread thread_;
};

// ---- The runtime's end --------------------------------------------------------------------
class Px4DdsLink final : public VehicleLink {
 public:
  explicit Px4DdsLink(const Px4LinkOptions& o) : opt_(o) { sem_init(&odom_sem_, 0, 0); }
  ~Px4DdsLink() override {
    outbox_.reset();  // the writer thread stops before its writers go
    node_.reset();    // endpoints go before the listeners
    sem_destroy(&odom_sem_);
  }

  bool Open(std::string* error) {
    node_ = std::make_unique<Node>();
    if (!node_->Open(opt_.domain_id, opt_.participant_name, error)) return false;
    const Px4Version v = opt_.version.value_or(Px4Version::kV1_15);  // layouts other than status: the same
    offboard_ = node_->AddWriter<OffboardControlMode>(kOffboardControlModeTopic, kOffboardControlModeSize, v, false, &wl_[0], error);
    command_ = offboard_ ? node_->AddWriter<VehicleCommand>(kVehicleCommandTopic, kVehicleCommandSize, v, true, &wl_[1], error) : nullptr;
    motors_ = command_ ? node_->AddWriter<ActuatorMotors>(kActuatorMotorsTopic, kActuatorMotorsSize, v, false, &wl_[2], error) : nullptr;
    servos_ = motors_ ? node_->AddWriter<ActuatorServos>(kActuatorServosTopic, kActuatorServosSize, v, false, &wl_[3], error) : nullptr;
    // Not required for the link to be up (an older flight stack, or float-sim sitl built before
    // it read it): PX4 v1.15 and v1.16 subscribe to it.
    thrust_ = servos_ ? node_->AddWriter<VehicleThrustSetpoint>(kVehicleThrustSetpointTopic, kVehicleThrustSetpointSize, v, false, &thrust_wl_, error) : nullptr;
    if (!thrust_) return false;
    outbox_ = std::make_unique<Outbox>(offboard_, command_, motors_, servos_, thrust_);
    if (!node_->AddReader<VehicleOdometry>(kVehicleOdometryTopic, kVehicleOdometrySize, v, &odom_l_, 1, error)) return false;
    // The status topic of the release asked for, or both (the release is the one PX4 publishes).
    for (int i = 0; i < 2; ++i) {
      const Px4Version rv = i == 0 ? Px4Version::kV1_15 : Px4Version::kV1_16;
      if (opt_.version && *opt_.version != rv) continue;
      if (!node_->AddReader<VehicleStatus>(VehicleStatusTopic(rv), kStatusTypeSize, rv, &status_l_[i], 1, error)) return false;
      status_read_[i] = true;
    }
    return true;
  }

  bool Connected() const noexcept override {
    for (const auto& w : wl_)
      if (w.matched.load() <= 0) return false;
    if (odom_l_.matched.load() <= 0 || (status_l_[0].matched.load() <= 0 && status_l_[1].matched.load() <= 0))
      return false;
    const uint64_t last = std::max(odom_.last_us.load(), status_.last_us.load());
    return last == 0 || MonotonicUs() - last <= static_cast<uint64_t>(opt_.peer_silence_s * 1e6);
  }
  bool SignalsOdometry() const noexcept override { return true; }
  bool WaitOdometry(LoopClock*, uint64_t deadline_us) noexcept override {
    // deadline_us is CLOCK_MONOTONIC (the loop's MonotonicClock, MonotonicUs()).
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(deadline_us / 1000000u);
    ts.tv_nsec = static_cast<long>((deadline_us % 1000000u) * 1000u);
    while (!odom_.fresh_flag.load()) {
      if (sem_clockwait(&odom_sem_, CLOCK_MONOTONIC, &ts) != 0 && errno != EINTR) break;  // ETIMEDOUT
    }
    return odom_.fresh_flag.load();
  }
  bool OdometryDelivery(uint64_t* delivered, uint64_t* lost) const noexcept override {
    *delivered = odom_l_.delivered.load();
    *lost = odom_l_.lost.load();
    return true;
  }
  void Describe(char* buf, size_t cap) const noexcept override {
    if (cap == 0) return;
    const int d = detected_.load();
    if (d != 0) {
      std::snprintf(buf, cap, "PX4 %s (status on %s), DDS domain %d", ToString(d == 1 ? Px4Version::kV1_15 : Px4Version::kV1_16),
                    VehicleStatusTopic(d == 1 ? Px4Version::kV1_15 : Px4Version::kV1_16).topic, opt_.domain_id);
      return;
    }
    // Nothing heard yet: the topics without a peer.
    size_t n = static_cast<size_t>(std::snprintf(buf, cap, "DDS domain %d, no peer on", opt_.domain_id));
    auto add = [&](const char* what) {
      if (n < cap) n += static_cast<size_t>(std::snprintf(buf + n, cap - n, " %s", what));
    };
    const TopicNames out[4] = {kOffboardControlModeTopic, kVehicleCommandTopic, kActuatorMotorsTopic, kActuatorServosTopic};
    for (int i = 0; i < 4; ++i)
      if (wl_[i].matched.load() <= 0) add(out[i].topic);
    if (odom_l_.matched.load() <= 0) add(kVehicleOdometryTopic.topic);
    if (status_l_[0].matched.load() <= 0 && status_l_[1].matched.load() <= 0) {
      if (status_read_[0]) add("rt/fmu/out/vehicle_status (PX4 v1.15)");
      if (status_read_[1]) add("rt/fmu/out/vehicle_status_v1 (PX4 v1.16)");
    }
  }
  bool PollOdometry(LinkOdometry* out) noexcept override {
    VehicleOdometry m;
    uint64_t rx = 0;
    if (!odom_.Take(&m, &rx)) return false;
    LinkOdometry o;
    if (!OdometryToOurs(m, &o)) return false;
    o.received_us = rx;
    *out = o;
    return true;
  }
  bool PollStatus(LinkStatus* out) noexcept override {
    VehicleStatus m;
    uint64_t rx = 0;
    if (!status_.Take(&m, &rx)) return false;
    out->timestamp_us = m.timestamp;
    out->received_us = rx;
    out->armed = m.arming_state == kArmingStateArmed;
    out->offboard = m.nav_state == kNavStateOffboard;
    out->failsafe = m.failsafe;
    out->airborne = m.takeoff_time != 0;
    out->nav_state = m.nav_state;
    out->arming_state = m.arming_state;
    out->disarm_reason = m.latest_disarming_reason;
    return true;
  }
  bool PublishOffboardHeartbeat(uint64_t now_us) noexcept override {
    OffboardControlMode m;
    m.timestamp = now_us;
    m.direct_actuator = true;
    return outbox_->Heartbeat(m);
  }
  bool SendCommand(LinkCommand c, uint64_t now_us) noexcept override {
    VehicleCommand m;
    m.timestamp = now_us;
    switch (c) {
      case LinkCommand::kSetOffboard:
        m.command = kCmdDoSetMode;
        m.param1 = 1;  // MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        m.param2 = 6;  // PX4_CUSTOM_MAIN_MODE_OFFBOARD
        break;
      case LinkCommand::kArm:
        m.command = kCmdComponentArmDisarm;
        m.param1 = 1;
        break;
      case LinkCommand::kDisarm:
        m.command = kCmdComponentArmDisarm;
        m.param1 = 0;
        break;
    }
    m.target_system = opt_.target_system;
    m.target_component = opt_.target_component;
    m.source_system = opt_.source_system;
    m.source_component = opt_.source_component;
    m.from_external = true;
    return outbox_->Command(m);
  }
  bool PublishActuators(const LinkActuators& a) noexcept override {
    ActuatorMotors mo;
    ActuatorServos se;
    ActuatorsToPx4(a, opt_.outputs, &mo, &se);
    return outbox_->Actuators(mo, se);
  }

 private:
  Px4LinkOptions opt_;
  Slot<VehicleOdometry> odom_;
  Slot<VehicleStatus> status_;  // last_us read by Connected()
  sem_t odom_sem_;              // posted per odometry sample (WaitOdometry)
  std::atomic<int> detected_{0};  // status heard on: 1 vehicle_status (v1.15), 2 vehicle_status_v1
  bool status_read_[2] = {false, false};
  SlotListener<VehicleOdometry> odom_l_{[this](const VehicleOdometry& m) {
    odom_.Store(m);
    sem_post(&odom_sem_);
  }};
  SlotListener<VehicleStatus> status_l_[2] = {
      SlotListener<VehicleStatus>{[this](const VehicleStatus& m) {
        detected_.store(1);
        status_.Store(m);
      }},
      SlotListener<VehicleStatus>{[this](const VehicleStatus& m) {
        detected_.store(2);
        status_.Store(m);
      }}};
  WriterListener wl_[4];
  WriterListener thrust_wl_;
  std::unique_ptr<Node> node_;
  dds::DataWriter *offboard_ = nullptr, *command_ = nullptr, *motors_ = nullptr, *servos_ = nullptr, *thrust_ = nullptr;
  std::unique_ptr<Outbox> outbox_;
};

// ---- PX4's end (float-sim sitl) -----------------------------------------------------------
class FlightStackPeer final : public Px4FlightStackPeer {
 public:
  explicit FlightStackPeer(Px4Version v) : v_(v) {}
  ~FlightStackPeer() override { node_.reset(); }

  bool Open(int domain, std::string* error) {
    node_ = std::make_unique<Node>();
    if (!node_->Open(domain, "float-sim-px4", error)) return false;
    odom_w_ = node_->AddWriter<VehicleOdometry>(kVehicleOdometryTopic, kVehicleOdometrySize, v_, false, &wl_[0], error);
    status_w_ = odom_w_ ? node_->AddWriter<VehicleStatus>(VehicleStatusTopic(v_), kStatusTypeSize, v_, false, &wl_[1], error) : nullptr;
    if (!status_w_) return false;
    return node_->AddReader<OffboardControlMode>(kOffboardControlModeTopic, kOffboardControlModeSize, v_, &off_l_, 4, error) &&
           node_->AddReader<VehicleCommand>(kVehicleCommandTopic, kVehicleCommandSize, v_, &cmd_l_, 16, error) &&
           node_->AddReader<ActuatorMotors>(kActuatorMotorsTopic, kActuatorMotorsSize, v_, &mot_l_, 1, error) &&
           node_->AddReader<ActuatorServos>(kActuatorServosTopic, kActuatorServosSize, v_, &srv_l_, 1, error) &&
           node_->AddReader<VehicleThrustSetpoint>(kVehicleThrustSetpointTopic, kVehicleThrustSetpointSize, v_, &thr_l_, 1, error);
  }
  bool RuntimeMatched() const noexcept override {
    return off_l_.matched.load() > 0 && wl_[0].matched.load() > 0;
  }
  bool PollOffboard(OffboardControlMode* m, uint64_t* count) noexcept override {
    return off_.Take(m, nullptr, count);
  }
  bool PollCommand(VehicleCommand* m) noexcept override { return cmds_.Pop(m); }
  bool PollMotors(ActuatorMotors* m, uint64_t* rx) noexcept override { return mot_.Take(m, rx); }
  bool PollServos(ActuatorServos* m) noexcept override { return srv_.Take(m); }
  bool PollThrustSetpoint(VehicleThrustSetpoint* m) noexcept override { return thr_.Take(m); }
  bool PublishOdometry(const VehicleOdometry& m) noexcept override {
    return odom_w_->write(const_cast<VehicleOdometry*>(&m));
  }
  bool PublishStatus(const VehicleStatus& m) noexcept override {
    return status_w_->write(const_cast<VehicleStatus*>(&m));
  }

 private:
  Px4Version v_;
  Slot<OffboardControlMode> off_;
  CommandQueue cmds_;
  Slot<ActuatorMotors> mot_;
  Slot<ActuatorServos> srv_;
  SlotListener<OffboardControlMode> off_l_{StoreInto(&off_)};
  ReaderListener<VehicleCommand> cmd_l_{[this](const VehicleCommand& c) { cmds_.Push(c); }};
  SlotListener<ActuatorMotors> mot_l_{StoreInto(&mot_)};
  SlotListener<ActuatorServos> srv_l_{StoreInto(&srv_)};
  Slot<VehicleThrustSetpoint> thr_;
  SlotListener<VehicleThrustSetpoint> thr_l_{StoreInto(&thr_)};
  WriterListener wl_[2];
  std::unique_ptr<Node> node_;
  dds::DataWriter *odom_w_ = nullptr, *status_w_ = nullptr;
};

}  // namespace

std::unique_ptr<VehicleLink> OpenPx4DdsLink(const Px4LinkOptions& options, std::string* error) {
  auto link = std::make_unique<Px4DdsLink>(options);
  if (!link->Open(error)) return nullptr;
  return link;
}

std::unique_ptr<Px4FlightStackPeer> OpenPx4FlightStackPeer(int domain_id, Px4Version version,
                                                           std::string* error) {
  auto peer = std::make_unique<FlightStackPeer>(version);
  if (!peer->Open(domain_id, error)) return nullptr;
  return peer;
}

}  // namespace flt::px4
