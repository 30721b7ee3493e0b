#pragma once
// The device's per-sample CSV log (private to the board library).
#include <cstdio>
#include <string>

#include "pmc/board/emulator.hpp"

namespace pmc::board {

class DeviceLog {
 public:
  explicit DeviceLog(const std::string& path);  // empty: no log
  ~DeviceLog();
  void write(const EmittedPacket& p);
  void finish();  // rename .partial -> path

 private:
  std::string path_, tmp_;
  std::FILE* f_ = nullptr;
};

}  // namespace pmc::board
