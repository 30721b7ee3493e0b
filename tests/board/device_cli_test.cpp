// `pmcsim device` end to end: the pty contract with a second process reading through termios, file
// output, the log's columns and bad usage.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "pmc/firmware/packet.hpp"

namespace {

const std::string kBin = PMC_BINARY_DIR;

struct Logged {
  unsigned seq;
  float q[4];
};

std::vector<Logged> read_log(const std::string& path, std::string* header) {
  std::ifstream in(path);
  std::getline(in, *header);
  std::vector<Logged> out;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    Logged l{unsigned(std::stoul(f[9])),
             {std::stof(f[5]), std::stof(f[6]), std::stof(f[7]), std::stof(f[8])}};
    out.push_back(l);
  }
  return out;
}

// The reader process: termios raw at 460800 baud, read until the device hangs up or goes quiet.
[[noreturn]] void reader_process(const std::string& pty, const std::string& out_path) {
  const int fd = open(pty.c_str(), O_RDONLY | O_NOCTTY);
  if (fd < 0) _exit(3);
  termios t{};
  tcgetattr(fd, &t);
  cfmakeraw(&t);
  cfsetispeed(&t, B460800);
  cfsetospeed(&t, B460800);
  tcsetattr(fd, TCSANOW, &t);
  std::FILE* out = std::fopen(out_path.c_str(), "wb");
  unsigned char buf[4096];
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 2000) <= 0) break;
    const ssize_t n = read(fd, buf, sizeof buf);
    if (n <= 0) break;
    std::fwrite(buf, 1, std::size_t(n), out);
  }
  std::fclose(out);
  _exit(0);
}

TEST(DeviceCli, PtySecondProcessDecodesEveryLoggedPacket) {
  const std::string log = kBin + "/test_device_pty.csv", bytes = kBin + "/test_device_pty.bin";
  const std::string cmd = std::string(PMCSIM_EXE) +
                          " device --pty --pre-roll-s 0.2 --duration-s 1.5 --packet extended" +
                          " --imperfections calibratable --log " + log;
  std::FILE* dev = popen(cmd.c_str(), "r");
  ASSERT_NE(dev, nullptr);
  char line[512];
  ASSERT_NE(std::fgets(line, sizeof line, dev), nullptr);
  std::string first(line);
  ASSERT_EQ(first.rfind("pty=", 0), 0u) << first;
  const std::string pty = first.substr(4, first.find('\n') - 4);
  const pid_t child = fork();
  if (child == 0) reader_process(pty, bytes);
  std::string rest;
  while (std::fgets(line, sizeof line, dev)) rest += line;
  EXPECT_EQ(pclose(dev), 0) << rest;
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_EQ(rest.rfind("epoch_unix_s=", 0), 0u) << rest;
  EXPECT_NE(rest.find("dropped=0"), std::string::npos) << rest;

  std::string header;
  const auto logged = read_log(log, &header);
  EXPECT_EQ(header.rfind("t_s,true_qw,true_qx,true_qy,true_qz,est_qw,est_qx,est_qy,est_qz,", 0),
            0u);
  std::ifstream in(bytes, std::ios::binary);
  const std::vector<unsigned char> data((std::istreambuf_iterator<char>(in)),
                                        std::istreambuf_iterator<char>());
  std::vector<pmc::firmware::PacketData> got;
  for (std::size_t i = 0; i + pmc::firmware::kExtendedPacketBytes <= data.size();) {
    pmc::firmware::PacketData d{};
    if (pmc::firmware::decode_extended(&data[i], &d)) {
      got.push_back(d);
      i += pmc::firmware::kExtendedPacketBytes;
    } else {
      ++i;
    }
  }
  ASSERT_EQ(logged.size(), std::size_t(1.7 * 300));
  ASSERT_EQ(got.size(), logged.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(got[i].seq, logged[i].seq) << i;
    for (int k = 0; k < 4; ++k) ASSERT_EQ(got[i].q_wxyz[k], logged[i].q[k]) << i;
  }
}

TEST(DeviceCli, FileOutputAndLog) {
  const std::string out = kBin + "/test_device_file.bin", log = kBin + "/test_device_file.csv";
  const std::string cmd = std::string(PMCSIM_EXE) +
                          " device --motion wobble --duration-s 2 --out " + out + " --log " + log +
                          " > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream f(out, std::ios::binary | std::ios::ate);
  // 5 s pre-roll + 2 s at 300 Hz on a clock 2000 ppm slow (the default board): ceil(7 · 299.4)
  // samples.
  const std::size_t n = std::size_t(std::ceil(7 * 300 * (1 - 2000e-6)));
  EXPECT_EQ(std::size_t(f.tellg()), n * pmc::firmware::kPaperPacketBytes);
  std::string header;
  EXPECT_EQ(read_log(log, &header).size(), n);
}

// --kind optical: pose packets with a valid translation at 80 Hz and a clock packet a second, back
// to back in the file; the translation moves with the motion's rotation about its pivot.
TEST(DeviceCli, OpticalKindWritesPosePacketsWithTranslation) {
  namespace fw = pmc::firmware;
  const std::string out = kBin + "/test_device_optical.bin";
  const std::string cmd = std::string(PMCSIM_EXE) +
                          " device --kind optical --motion fig9-moderate --duration-s 3 --out " +
                          out + " > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream f(out, std::ios::binary);
  const std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(f)),
                                    std::istreambuf_iterator<char>());
  std::size_t at = 0, poses = 0, clocks = 0;
  float t_min = 1e9f, t_max = -1e9f;
  while (at < b.size()) {
    ASSERT_GE(b.size() - at, fw::kClockPacketBytes) << at;
    if (b[at + 2] == fw::kClockVersion) {
      fw::ClockData c;
      ASSERT_TRUE(fw::decode_clock(b.data() + at, &c)) << at;
      EXPECT_EQ(c.scan0_device_time_us, 5000000u);  // the 5 s pre-roll on the tracker's clock
      ++clocks, at += fw::kClockPacketBytes;
      continue;
    }
    fw::PacketData d;
    ASSERT_TRUE(fw::decode_pose(b.data() + at, &d)) << at;
    EXPECT_EQ(d.pose_flags, fw::kPoseFlagTranslationValid);
    t_min = std::min(t_min, d.t_mm[2]), t_max = std::max(t_max, d.t_mm[2]);
    ++poses, at += fw::kPosePacketBytes;
  }
  // 8 s from power-up at 80 Hz, less what occlusions hid; one clock packet a second.
  EXPECT_LE(poses, 640u);
  EXPECT_GE(poses, 500u);
  EXPECT_EQ(clocks, 8u);
  EXPECT_GT(t_max - t_min, 0.1f);  // the marker moved
}

TEST(DeviceCli, BadUsageExitsTwo) {
  const std::string exe = PMCSIM_EXE;
  for (const std::string args :
       {" device --out /dev/null --imperfections most", " device",
        " device --out /dev/null --motion nosuch", " device --out /dev/null --packet csv",
        " device --out /dev/null --pty-link /tmp/x"}) {
    const int rc = std::system((exe + args + " > /dev/null 2>&1").c_str());
    EXPECT_EQ(WEXITSTATUS(rc), 2) << args;
  }
}

}  // namespace

namespace {

TEST(CalibrateCli, TumbleLogFitLoadsIntoDevice) {
  const std::string exe = PMCSIM_EXE, log = kBin + "/test_cal_tumble.csv",
                    cal = kBin + "/test_cal.txt";
  ASSERT_EQ(
      std::system(
          (exe + " device --motion calibration --duration-s 40 --scan-s 0 --out /dev/null --log " +
           log + " > /dev/null")
              .c_str()),
      0);
  std::FILE* p = popen((exe + " calibrate " + log + " -o " + cal).c_str(), "r");
  char line[512] = {0};
  ASSERT_NE(std::fgets(line, sizeof line, p), nullptr);
  EXPECT_EQ(pclose(p), 0);
  const std::string out(line);
  const auto pos = out.find("mag_residual_rms=");
  ASSERT_NE(pos, std::string::npos) << out;
  EXPECT_LT(std::stod(out.substr(pos + 17)), 1e-3) << out;
  EXPECT_EQ(std::system((exe + " device --duration-s 1 --out /dev/null --calibration " + cal +
                         " > /dev/null")
                            .c_str()),
            0);
  EXPECT_EQ(WEXITSTATUS(std::system(
                (exe + " calibrate /nonexistent.csv -o " + cal + " 2> /dev/null").c_str())),
            2);
  EXPECT_EQ(WEXITSTATUS(std::system((exe + " calibrate " + cal + " 2> /dev/null").c_str())),
            2);  // not a log
}

}  // namespace

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

namespace {

TEST(DeviceCli, TcpEndpointAndPtyLink) {
  const std::string exe = PMCSIM_EXE;
  std::FILE* dev = popen(
      (exe + " device --tcp 127.0.0.1:0 --pre-roll-s 0.3 --duration-s 1 --packet paper").c_str(),
      "r");
  char line[256];
  ASSERT_NE(std::fgets(line, sizeof line, dev), nullptr);
  const std::string first(line);
  ASSERT_EQ(first.rfind("tcp=127.0.0.1:", 0), 0u) << first;
  const int port = std::stoi(first.substr(14));
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(uint16_t(port));
  inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
  ASSERT_EQ(connect(s, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  std::vector<unsigned char> data;
  unsigned char buf[4096];
  for (ssize_t n; (n = read(s, buf, sizeof buf)) > 0;) data.insert(data.end(), buf, buf + n);
  close(s);
  while (std::fgets(line, sizeof line, dev)) {
  }
  EXPECT_EQ(pclose(dev), 0);
  // Connected right after the endpoint was printed: nearly all 1.3 s × 299.4 packets arrive, whole.
  ASSERT_EQ(data.size() % pmc::firmware::kPaperPacketBytes, 0u);
  const std::size_t n = data.size() / pmc::firmware::kPaperPacketBytes;
  EXPECT_GT(n, 350u);
  EXPECT_LE(n, 390u);
  for (std::size_t i = 0; i < n; ++i) {
    pmc::firmware::PacketData d{};
    ASSERT_TRUE(pmc::firmware::decode_paper(&data[i * pmc::firmware::kPaperPacketBytes], &d)) << i;
  }

  const std::string link = kBin + "/test_device_pty_link";
  std::FILE* dev2 = popen(
      (exe + " device --pty --pty-link " + link + " --pre-roll-s 0 --duration-s 0.3").c_str(), "r");
  ASSERT_NE(std::fgets(line, sizeof line, dev2), nullptr);
  const std::string pty = std::string(line).substr(4, std::string(line).find('\n') - 4);
  char target[256] = {0};
  ASSERT_GT(readlink(link.c_str(), target, sizeof target - 1), 0);
  EXPECT_EQ(std::string(target), pty);
  while (std::fgets(line, sizeof line, dev2)) {
  }
  EXPECT_EQ(pclose(dev2), 0);
  EXPECT_NE(access(link.c_str(), F_OK), 0);  // removed at exit
}

}  // namespace

// `device --frame`: every packet carries X·q̂ (and a pose kind's X·t̂), so relative rotations are
// X·B·Xᵀ; checked packet by packet against the same run without the frame, with matrices.
namespace {
std::vector<pmc::firmware::PacketData> optical_poses(const std::string& extra,
                                                     const std::string& name) {
  namespace fw = pmc::firmware;
  const std::string out = kBin + "/" + name;
  const std::string cmd = std::string(PMCSIM_EXE) +
                          " device --kind optical --motion fig9-moderate --duration-s 2 --out " +
                          out + " " + extra + " > /dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream f(out, std::ios::binary);
  const std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(f)),
                                    std::istreambuf_iterator<char>());
  std::vector<fw::PacketData> poses;
  for (std::size_t at = 0; at + fw::kClockPacketBytes <= b.size();) {
    if (b[at + 2] == fw::kClockVersion) {
      at += fw::kClockPacketBytes;
      continue;
    }
    fw::PacketData d;
    if (!fw::decode_pose(b.data() + at, &d)) {
      ADD_FAILURE() << "bad pose packet at " << at;
      break;
    }
    poses.push_back(d);
    at += fw::kPosePacketBytes;
  }
  return poses;
}
}  // namespace

TEST(DeviceCli, FrameAppliesXToEveryReportedPose) {
  const Eigen::Matrix3d x =
      Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const Eigen::Quaterniond qx(x);
  const std::string frame = kBin + "/test_device_frame.txt";
  {
    std::ofstream f(frame);
    f.precision(15);
    f << "# X\n" << qx.w() << " " << qx.x() << " " << qx.y() << " " << qx.z() << "\n";
  }
  const auto plain = optical_poses("", "test_device_frame_plain.bin");
  const auto framed = optical_poses("--frame " + frame, "test_device_frame_framed.bin");
  ASSERT_EQ(plain.size(), framed.size());
  ASSERT_GT(plain.size(), 100u);
  const auto rot = [](const float* q) {
    return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
  };
  double worst_r = 0, worst_t = 0;
  for (std::size_t i = 0; i < plain.size(); ++i) {
    EXPECT_EQ(plain[i].seq, framed[i].seq);
    worst_r = std::max(worst_r, (rot(framed[i].q_wxyz) - x * rot(plain[i].q_wxyz)).norm());
    const Eigen::Vector3d t(plain[i].t_mm[0], plain[i].t_mm[1], plain[i].t_mm[2]);
    const Eigen::Vector3d t2(framed[i].t_mm[0], framed[i].t_mm[1], framed[i].t_mm[2]);
    worst_t = std::max(worst_t, (t2 - x * t).norm());
  }
  EXPECT_LT(worst_r, 1e-5);  // float32 on the wire
  EXPECT_LT(worst_t, 1e-3);  // mm, float32
  // The relative rotation between two packets is conjugated: R'ᵢR'₀ᵀ = X·(RᵢR₀ᵀ)·Xᵀ.
  const Eigen::Matrix3d rel = rot(plain.back().q_wxyz) * rot(plain.front().q_wxyz).transpose();
  const Eigen::Matrix3d rel2 = rot(framed.back().q_wxyz) * rot(framed.front().q_wxyz).transpose();
  EXPECT_LT((rel2 - x * rel * x.transpose()).norm(), 1e-5);
}
