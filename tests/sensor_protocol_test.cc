// The bench's wire protocols: ATI Net F/T RDT, Bota-style serial frames, FLOAT actuator frames,
// and the sequence bookkeeping that makes loss and reordering visible.
#include <gtest/gtest.h>
#include <pty.h>
#include <unistd.h>

#include "runtime/io/actuator_link.h"
#include "ident/sensors/bota_serial.h"
#include "ident/sensors/netft_rdt.h"
#include "ident/sensors/sensor_uri.h"
#include "runtime/io/wire.h"
#include "tests/bench_fakes.h"
#include "tests/test_util.h"

namespace flt {
namespace {

TEST(SensorProtocol, RdtRequestAndRecordLayoutIsBigEndian) {
  uint8_t req[kRdtRequestSize];
  EncodeRdtRequest(kRdtStartRealtime, 0, req);
  const uint8_t want[8] = {0x12, 0x34, 0x00, 0x02, 0, 0, 0, 0};
  EXPECT_EQ(0, std::memcmp(req, want, 8));
  EncodeRdtRequest(kRdtBias, 7, req);
  EXPECT_EQ(req[3], 0x42);
  EXPECT_EQ(req[7], 7);
  uint16_t cmd;
  uint32_t n;
  EXPECT_TRUE(DecodeRdtRequest(req, 8, &cmd, &n));
  EXPECT_EQ(cmd, kRdtBias);
  req[0] = 0;
  EXPECT_FALSE(DecodeRdtRequest(req, 8, &cmd, &n));

  RdtRecord r;
  r.rdt_sequence = 0x01020304;
  r.ft_sequence = 5;
  r.status = 0x80000000u;
  r.counts[0] = -1;
  r.counts[5] = 123456789;
  uint8_t b[kRdtRecordSize * 2];
  EncodeRdtRecord(r, b);
  EXPECT_EQ(b[0], 0x01);
  EXPECT_EQ(b[3], 0x04);
  EXPECT_EQ(b[12], 0xFF);  // Fx = -1, two's complement
  EncodeRdtRecord(r, b + kRdtRecordSize);
  EXPECT_EQ(RdtRecordCount(72), 2);  // buffered mode
  EXPECT_EQ(RdtRecordCount(35), -1);
  EXPECT_EQ(RdtRecordCount(0), -1);
  const RdtRecord d = DecodeRdtRecord(b, 1);
  EXPECT_EQ(d.rdt_sequence, r.rdt_sequence);
  EXPECT_EQ(d.status, r.status);
  EXPECT_EQ(d.counts[0], -1);
  EXPECT_EQ(d.counts[5], 123456789);
}

TEST(SensorProtocol, SequenceTrackerCountsGapsLateAndDuplicatePackets) {
  SequenceTracker t;
  LinkStats s;
  for (uint32_t q : {10u, 11u, 13u, 14u}) EXPECT_TRUE(t.Observe(q, &s));
  EXPECT_EQ(s.lost, 1u);  // 12
  EXPECT_TRUE(t.Observe(12, &s));  // late: fills its gap
  EXPECT_EQ(s.lost, 0u);
  EXPECT_EQ(s.reordered, 1u);
  EXPECT_FALSE(t.Observe(13, &s));
  EXPECT_EQ(s.duplicates, 1u);
  // Wrap-around of the 32-bit counter is not a gap.
  SequenceTracker w;
  LinkStats sw;
  for (uint32_t q : {0xFFFFFFFEu, 0xFFFFFFFFu, 0u, 1u}) w.Observe(q, &sw);
  EXPECT_EQ(sw.lost, 0u);
  EXPECT_EQ(sw.resyncs, 0u);
  // A device restart (sequence further back than the window) resynchronises instead of
  // inventing losses or late packets.
  SequenceTracker r;
  LinkStats sr;
  r.Observe(100000, &sr);
  r.Observe(5, &sr);
  r.Observe(6, &sr);
  EXPECT_EQ(sr.resyncs, 1u);
  EXPECT_EQ(sr.lost, 0u);
  EXPECT_EQ(sr.reordered, 0u);
}

TEST(SensorProtocol, Crc16X25MatchesTheStandardCheckValue) {
  const char* check = "123456789";
  EXPECT_EQ(wire::Crc16X25(reinterpret_cast<const uint8_t*>(check), 9), 0x906E);
}

TEST(SensorProtocol, BotaParserResynchronisesAfterGarbageAndCorruption) {
  std::vector<uint8_t> stream = {0x00, 0xAA, 0x13};  // garbage, including a false header
  std::vector<BotaFrame> sent;
  for (int k = 0; k < 20; ++k) {
    BotaFrame f;
    f.status = k == 3 ? 2 : 0;
    for (int i = 0; i < 6; ++i) f.w[i] = static_cast<float>(k + 0.25 * i);
    f.timestamp = 1000u * static_cast<uint32_t>(k);
    f.temperature = 30.5f;
    uint8_t b[kBotaFrameSize];
    EncodeBotaFrame(f, b);
    if (k == 7) b[10] ^= 0x40;  // corrupted in transit
    stream.insert(stream.end(), b, b + kBotaFrameSize);
    if (k != 7) sent.push_back(f);
  }
  // Fed in odd-sized chunks, as a serial port delivers them.
  BotaFrameParser p;
  LinkStats s;
  std::vector<BotaFrame> got;
  size_t pos = 0;
  while (pos < stream.size()) {
    const size_t chunk = std::min<size_t>(13, stream.size() - pos);
    size_t used = 0;
    while (used < chunk) {
      used += p.Feed(stream.data() + pos + used, chunk - used, &s);
      BotaFrame f;
      while (p.Next(&f, &s)) got.push_back(f);
    }
    pos += chunk;
  }
  ASSERT_EQ(got.size(), sent.size());
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].timestamp, sent[i].timestamp);
    EXPECT_EQ(got[i].w[5], sent[i].w[5]);
  }
  EXPECT_GE(s.crc_errors, 1u);
  EXPECT_GT(s.skipped_bytes, 0u);
}

TEST(SensorProtocol, BotaSensorReadsFramesFromASerialLine) {
  int master, slave;
  char name[128];
  ASSERT_EQ(openpty(&master, &slave, name, nullptr, nullptr), 0);
  std::string err;
  SensorSettings ss;
  ss.bota_period_s = 0.001;
  auto sensor = OpenSensor(std::string("bota:") + name + "@460800", ss, &err);
  ASSERT_TRUE(sensor) << err;
  ASSERT_TRUE(sensor->Start(&err)) << err;
  for (uint32_t k : {0u, 1u, 2u, 4u}) {  // frame 3 never sent: one lost frame by the timestamps
    BotaFrame f;
    f.w[2] = 10.0f + static_cast<float>(k);
    f.status = k == 4 ? 2 : 0;
    f.timestamp = 1000u * k;  // us ticks, 1 ms period
    uint8_t b[kBotaFrameSize];
    EncodeBotaFrame(f, b);
    ASSERT_EQ(write(master, b, sizeof b), static_cast<ssize_t>(sizeof b));
  }
  std::vector<double> fz;
  FtSample smp;
  for (int i = 0; i < 4; ++i) {
    ASSERT_EQ(sensor->Read(&smp, 1000), ReadStatus::kSample);
    fz.push_back(smp.w[2]);
  }
  EXPECT_EQ(fz, (std::vector<double>{10, 11, 12, 14}));
  EXPECT_EQ(sensor->stats().lost, 1u);
  EXPECT_EQ(sensor->stats().flagged, 1u);
  EXPECT_EQ(sensor->Read(&smp, 30), ReadStatus::kTimeout);
  EXPECT_FALSE(sensor->Bias(&err));  // stated, not faked
  close(master);
  close(slave);
}

TEST(SensorProtocol, NetFtSensorConvertsCountsAndSendsBias) {
  test::FakeNetFtConfig c;
  c.noise_n = 0;
  c.counts_per_force = 1000;
  c.counts_per_torque = 100000;
  c.wrench = [](double* w) {
    for (int i = 0; i < 6; ++i) w[i] = 0.5 * (i + 1);
  };
  test::FakeNetFt dev(c);
  NetFtSensor s({"127.0.0.1", dev.port(), 1000, 100000, false});
  std::string err;
  ASSERT_TRUE(s.Start(&err)) << err;
  FtSample smp;
  ASSERT_EQ(s.Read(&smp, 2000), ReadStatus::kSample);
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(smp.w[i], 0.5 * (i + 1));
  ASSERT_TRUE(s.Bias(&err));
  for (int i = 0; i < 400 && dev.biases() == 0; ++i) s.Read(&smp, 5);
  EXPECT_EQ(dev.biases(), 1);
  s.Stop();
  EXPECT_FALSE(OpenSensor("ftp://x", {}, &err));
  EXPECT_NE(err.find("netft://"), std::string::npos);
}

TEST(SensorProtocol, ActuatorFramesRoundTripAndTheSerialDriverNeverAllocates) {
  ActuatorFrame f;
  f.flags = kActuatorArmed;
  f.sequence = 77;
  for (int i = 0; i < 6; ++i) f.u[i] = 0.1f * static_cast<float>(i);
  uint8_t b[kActuatorFrameSize];
  EncodeActuatorFrame(f, b);
  ActuatorFrame g;
  ASSERT_TRUE(DecodeActuatorFrame(b, sizeof b, &g));
  EXPECT_EQ(g.sequence, 77u);
  EXPECT_EQ(g.u[5], f.u[5]);
  b[9] ^= 1;
  EXPECT_FALSE(DecodeActuatorFrame(b, sizeof b, &g));

  int master, slave;
  char name[128];
  ASSERT_EQ(openpty(&master, &slave, name, nullptr, nullptr), 0);
  std::string err;
  auto d = OpenActuatorDriver(std::string("serial:") + name + "@115200", &err);
  ASSERT_TRUE(d) << err;
  const double u[6] = {0.5, 1.7, -30, 100, 0, 0};  // throttle 1.7 and 100 deg are clamped
  {
    test::AllocationGuard guard;
    EXPECT_EQ(d->Send(u), ActuatorStatus::kOk);
    EXPECT_EQ(d->SendZero(), ActuatorStatus::kOk);
    d->PollAcks();
    EXPECT_EQ(guard.count(), 0u);
  }
  const double bad[6] = {NAN, 0, 0, 0, 0, 0};
  EXPECT_EQ(d->Send(bad), ActuatorStatus::kRejected);
  uint8_t rx[2 * kActuatorFrameSize];
  size_t got = 0;
  for (int i = 0; i < 100 && got < sizeof rx; ++i) {
    if (WaitReadable(master, 20) <= 0) continue;
    const ssize_t n = read(master, rx + got, sizeof rx - got);
    if (n > 0) got += static_cast<size_t>(n);
  }
  ASSERT_EQ(got, sizeof rx);
  ASSERT_TRUE(DecodeActuatorFrame(rx, kActuatorFrameSize, &g));
  EXPECT_EQ(g.flags, kActuatorArmed);
  EXPECT_EQ(g.u[1], 1.0f);
  EXPECT_EQ(g.u[3], 90.0f);
  ASSERT_TRUE(DecodeActuatorFrame(rx + kActuatorFrameSize, kActuatorFrameSize, &g));
  EXPECT_EQ(g.flags, 0);
  // Acks arrive as a byte stream, after some noise.
  uint8_t ack[kActuatorAckSize + 3] = {0x55, 'F', 0x00};
  EncodeActuatorAck(0, g.sequence, ack + 3);
  ASSERT_EQ(write(master, ack, sizeof ack), static_cast<ssize_t>(sizeof ack));
  uint32_t acked = 0;
  for (int i = 0; i < 100 && acked != g.sequence; ++i) {
    usleep(2000);
    acked = d->PollAcks();
  }
  EXPECT_EQ(acked, g.sequence);
  d.reset();
  close(master);
  close(slave);
}

}  // namespace
}  // namespace flt
