#include "device_log.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "pmc/core/error.hpp"

namespace pmc::board {

DeviceLog::DeviceLog(const std::string& path) : path_(path), tmp_(path + ".partial") {
  if (path.empty()) return;
  f_ = std::fopen(tmp_.c_str(), "w");
  if (!f_) throw runtime_failure("--log: cannot open " + tmp_ + ": " + std::strerror(errno));
  std::fputs(
      "t_s,true_qw,true_qx,true_qy,true_qz,est_qw,est_qx,est_qy,est_qz,seq,device_time_us,send_end_"
      "s,"
      "raw_ax,raw_ay,raw_az,raw_gx,raw_gy,raw_gz,raw_mx,raw_my,raw_mz,"
      "bias_true_x_dps,bias_true_y_dps,bias_true_z_dps,bias_est_x_dps,bias_est_y_dps,bias_est_z_"
      "dps\n",
      f_);
}

DeviceLog::~DeviceLog() {
  if (f_) std::fclose(f_);
}

void DeviceLog::write(const EmittedPacket& p) {
  if (!f_) return;
  const auto& t = p.true_q_scanner_from_device;
  const auto& q = p.data.q_wxyz;
  constexpr double kDps = 180.0 / 3.14159265358979323846;
  std::fprintf(f_, "%.6f,%.9f,%.9f,%.9f,%.9f,%.9g,%.9g,%.9g,%.9g,%u,%u,%.6f", p.sample_time_s,
               t.w(), t.x(), t.y(), t.z(), double(q[0]), double(q[1]), double(q[2]), double(q[3]),
               unsigned(p.data.seq), unsigned(p.data.device_time_us), p.send_end_time_s);
  for (int i = 0; i < 9; ++i) std::fprintf(f_, ",%d", int(p.data.raw[i]));
  for (int i = 0; i < 3; ++i) std::fprintf(f_, ",%.5f", p.gyro_bias_true_rad_s(i) * kDps);
  for (int i = 0; i < 3; ++i) std::fprintf(f_, ",%.5f", p.gyro_bias_est_rad_s(i) * kDps);
  std::fputc('\n', f_);
}

void DeviceLog::finish() {
  if (!f_) return;
  if (std::fclose(f_) != 0)
    throw runtime_failure("--log: close " + tmp_ + ": " + std::strerror(errno));
  f_ = nullptr;
  std::filesystem::rename(tmp_, path_);
}

}  // namespace pmc::board
