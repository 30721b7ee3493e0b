#include <gtest/gtest.h>

#include "board_util.hpp"
#include "pmc/core/error.hpp"

namespace pmc::board {
namespace {

const phantoms::Trajectory kStill = test::sampled(3, [](double) { return phantoms::Pose{}; });

TEST(Emulator, DeterministicForSeed) {
  auto a = test::run(DeviceConfig::defaults(Imperfections::kAll, 9), kStill, 1);
  auto b = test::run(DeviceConfig::defaults(Imperfections::kAll, 9), kStill, 1);
  auto c = test::run(DeviceConfig::defaults(Imperfections::kAll, 10), kStill, 1);
  ASSERT_EQ(a.packets.size(), b.packets.size());
  bool differs = false;
  for (std::size_t i = 0; i < a.packets.size(); ++i) {
    ASSERT_EQ(a.packets[i].bytes, b.packets[i].bytes) << i;
    ASSERT_EQ(a.packets[i].send_end_time_s, b.packets[i].send_end_time_s);
    differs = differs || a.packets[i].bytes != c.packets[i].bytes;
  }
  EXPECT_TRUE(differs);
}

TEST(Emulator, TimingAndPacketContents) {
  DeviceConfig cfg = DeviceConfig::defaults(Imperfections::kCalibratable, 1);  // no clock error
  cfg.packet = PacketFormat::kExtended;
  DeviceEmulator dev(cfg, kStill, phantoms::ScannerGeometry::defaults());
  EXPECT_DOUBLE_EQ(dev.next_sample_time_s(), -5.0);  // power-up is the pre-roll before scan time 0
  for (int k = 0; k < 1600; ++k) {
    const EmittedPacket p = dev.next();
    ASSERT_EQ(p.size, firmware::kExtendedPacketBytes);
    EXPECT_NEAR(p.sample_time_s, k / 300.0 - 5.0, 1e-9);
    // Filter-to-send time, then 45 bytes of 10 bits at 460800 baud (the UART is idle in between).
    EXPECT_NEAR(p.send_end_time_s - p.sample_time_s, 0.9e-3 + 45 * 10 / 460800.0, 1e-12);
    firmware::PacketData d{};
    ASSERT_TRUE(firmware::decode_extended(p.bytes.data(), &d));
    EXPECT_EQ(d.seq, k);
    EXPECT_EQ(d.device_time_us, uint32_t(std::llround(k * 1e6 / 300)));
    for (int i = 0; i < 4; ++i) EXPECT_EQ(d.q_wxyz[i], p.data.q_wxyz[i]);
    if (k == 1500) {
      EXPECT_NEAR(p.sample_time_s, 0.0, 1e-9);
    }
  }
}

TEST(Emulator, ClockErrorChangesSampleRate) {
  DeviceEmulator dev(DeviceConfig::defaults(Imperfections::kAll, 1), kStill,
                     phantoms::ScannerGeometry::defaults());
  dev.next();
  const double t0 = dev.next().sample_time_s, t1 = dev.next().sample_time_s;
  EXPECT_NEAR(1.0 / (t1 - t0), 300 * (1 - 2000e-6), 1e-6);
}

TEST(Emulator, ProfilesAndBadInput) {
  EXPECT_EQ(parse_imperfections("calibratable"), Imperfections::kCalibratable);
  EXPECT_THROW(parse_imperfections("some"), Error);
  EXPECT_THROW(parse_packet_format("json"), Error);
  const BoardConfig none = make_board_config(Imperfections::kNone);
  EXPECT_FALSE(none.gyro.noise || none.mag.affine || none.mech.vibration ||
               none.mech.scanner_tilts);
  const BoardConfig cal = make_board_config(Imperfections::kCalibratable);
  EXPECT_TRUE(cal.gyro.orientation_bias && cal.mech.vibration && cal.accel.affine);
  EXPECT_FALSE(cal.mech.misalignment || cal.mech.creep || cal.mech.compliance ||
               cal.mech.clock_error || cal.mech.scanner_tilts);
  const auto tilted = scanner_for_board(phantoms::ScannerGeometry::defaults(),
                                        make_board_config(Imperfections::kAll).mech);
  EXPECT_NEAR(std::acos(tilted.b0_direction().z()) / test::kDeg, 0.1, 1e-9);
}

}  // namespace
}  // namespace pmc::board
