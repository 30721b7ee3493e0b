#pragma once
// A CSV log bounded in size: NAME.csv.partial while open; when it exceeds max_bytes it becomes
// NAME.1.csv (replacing an older one) and a fresh file starts, so at most 2 x max_bytes are kept.
// close() flushes and renames NAME.csv.partial to NAME.csv.
#include <cstdio>
#include <string>

namespace pmc::tracker {

class BoundedCsvLog {
 public:
  BoundedCsvLog(std::string dir, std::string name, std::string header, std::size_t max_bytes);
  ~BoundedCsvLog();
  BoundedCsvLog(const BoundedCsvLog&) = delete;
  BoundedCsvLog& operator=(const BoundedCsvLog&) = delete;

  // printf-style line without the newline; never throws (a failed write is counted and dropped).
  void line(const char* format, ...) __attribute__((format(printf, 2, 3)));
  void flush();
  void close();
  std::size_t dropped_lines() const { return dropped_; }

 private:
  void open_fresh();
  std::string path(const char* suffix) const;

  std::string dir_, name_, header_;
  std::size_t max_bytes_;
  std::FILE* file_ = nullptr;
  std::size_t written_ = 0;
  std::size_t dropped_ = 0;
};

}  // namespace pmc::tracker
