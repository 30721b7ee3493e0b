#include "csv_log.hpp"

#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include "pmc/core/error.hpp"

namespace pmc::tracker {

BoundedCsvLog::BoundedCsvLog(std::string dir, std::string name, std::string header,
                             std::size_t max_bytes)
    : dir_(std::move(dir)),
      name_(std::move(name)),
      header_(std::move(header)),
      max_bytes_(max_bytes) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  open_fresh();
  if (file_ == nullptr) throw runtime_failure("--log-dir: cannot write " + path(".csv.partial"));
}

BoundedCsvLog::~BoundedCsvLog() { close(); }

std::string BoundedCsvLog::path(const char* suffix) const {
  return (std::filesystem::path(dir_) / (name_ + suffix)).string();
}

void BoundedCsvLog::open_fresh() {
  file_ = std::fopen(path(".csv.partial").c_str(), "w");
  if (file_ == nullptr) return;
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 16);
  const int n = std::fprintf(file_, "%s\n", header_.c_str());
  written_ = n > 0 ? static_cast<std::size_t>(n) : 0;
}

void BoundedCsvLog::line(const char* format, ...) {
  if (file_ == nullptr) {
    ++dropped_;
    return;
  }
  std::va_list args;
  va_start(args, format);
  const int n = std::vfprintf(file_, format, args);
  va_end(args);
  if (n < 0 || std::fputc('\n', file_) == EOF) {
    ++dropped_;
    return;
  }
  written_ += static_cast<std::size_t>(n) + 1;
  if (written_ < max_bytes_) return;
  std::fclose(file_);
  std::error_code ec;
  std::filesystem::rename(path(".csv.partial"), path(".1.csv"), ec);
  open_fresh();
}

void BoundedCsvLog::flush() {
  if (file_ != nullptr) std::fflush(file_);
}

void BoundedCsvLog::close() {
  if (file_ == nullptr) return;
  std::fclose(file_);
  file_ = nullptr;
  std::error_code ec;
  std::filesystem::rename(path(".csv.partial"), path(".csv"), ec);
}

}  // namespace pmc::tracker
