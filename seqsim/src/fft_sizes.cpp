// FFT lengths (the rule and the run-time table of FFTW's speed) and the row pitch.
#include "fft_sizes.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "pmc/core/error.hpp"
#include "pmc/seqsim/fft_table.hpp"

namespace pmc::seqsim {
namespace {

bool smooth_235(int n) {
  for (int f : {2, 3, 5})
    while (n % f == 0) n /= f;
  return n == 1;
}

int smallest_smooth(int n) {
  int m = std::max(n, 1);
  while (!smooth_235(m)) ++m;
  return m;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

// The rows' own checks, shared by the constructor (`where` = source, row) and read() (path:line).
void check_rate(const FftRate& r, const FftRate* previous, const std::string& where) {
  if (r.length < 1 || r.length > FftTable::kMaxLength || !smooth_235(r.length))
    throw bad_input(where + ": length=" + std::to_string(r.length) +
                    " must be a 2,3,5-smooth integer in 1.." +
                    std::to_string(FftTable::kMaxLength));
  if (previous && r.length <= previous->length)
    throw bad_input(where + ": length=" + std::to_string(r.length) +
                    " must be greater than the previous row's " + std::to_string(previous->length));
  if (!std::isfinite(r.ns_per_point) || !(r.ns_per_point > 0)) {
    char v[32];
    std::snprintf(v, sizeof v, "%g", r.ns_per_point);
    throw bad_input(where + ": ns_per_point=" + v + " must be a finite number > 0");
  }
}

std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> f;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) f.push_back(trim(cell));
  if (!line.empty() && line.back() == ',') f.push_back("");
  return f;
}

FftRate parse_row(const std::string& line, const std::string& where) {
  const std::vector<std::string> f = cells(line);
  if (f.size() != 2)
    throw bad_input(where + ": expected 2 columns (" + FftTable::kHeader + "), got " +
                    std::to_string(f.size()) + " in '" + line + "'");
  char* end = nullptr;
  const long n = std::strtol(f[0].c_str(), &end, 10);
  if (f[0].empty() || end != f[0].c_str() + f[0].size() || n < 1 || n > FftTable::kMaxLength)
    throw bad_input(where + ": column length value '" + f[0] + "' must be an integer in 1.." +
                    std::to_string(FftTable::kMaxLength));
  const double ns = std::strtod(f[1].c_str(), &end);
  if (f[1].empty() || end != f[1].c_str() + f[1].size() || !std::isfinite(ns) || !(ns > 0))
    throw bad_input(where + ": column ns_per_point value '" + f[1] +
                    "' must be a finite number > 0");
  return {int(n), ns};
}

}  // namespace

int next_235_even(int n) {
  int m = std::max(n, 2);
  if (m % 2) ++m;
  while (!smooth_235(m)) m += 2;
  return m;
}

FftTable::FftTable(std::vector<FftRate> rates, std::string source)
    : rates_(std::move(rates)), source_(std::move(source)) {
  if (rates_.empty()) throw bad_input(source_ + ": no rows (a table needs at least one length)");
  for (size_t i = 0; i < rates_.size(); ++i)
    check_rate(rates_[i], i ? &rates_[i - 1] : nullptr, source_ + ": row " + std::to_string(i + 1));
}

FftTable FftTable::read(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw bad_input("fft table " + path + ": cannot open for reading");
  std::vector<FftRate> rates;
  std::string line;
  bool header_seen = false;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    const std::string t = trim(line), where = "fft table " + path + ":" + std::to_string(line_no);
    if (t.empty() || t[0] == '#') continue;
    if (!header_seen) {
      const auto h = cells(t);
      if (h.size() != 2 || h[0] + "," + h[1] != kHeader)
        throw bad_input(where + ": header '" + t + "' must be '" + std::string(kHeader) + "'");
      header_seen = true;
      continue;
    }
    rates.push_back(parse_row(t, where));
    check_rate(rates.back(), rates.size() > 1 ? &rates[rates.size() - 2] : nullptr, where);
  }
  if (rates.empty())
    throw bad_input("fft table " + path + ": no data rows (empty file or header only); expected '" +
                    std::string(kHeader) + "' and one row per length");
  return FftTable(std::move(rates), "fft table " + path);
}

void FftTable::write(const std::string& path, const std::vector<std::string>& comments) const {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw runtime_failure("fft table " + path + ": cannot open for writing");
  for (const auto& c : comments) std::fprintf(f, "# %s\n", c.c_str());
  std::fprintf(f, "%s\n", kHeader);
  for (const auto& r : rates_) std::fprintf(f, "%d,%.4g\n", r.length, r.ns_per_point);
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) throw runtime_failure("fft table " + path + ": write failed");
}

const FftRate* FftTable::find(int length) const {
  const auto it = std::lower_bound(rates_.begin(), rates_.end(), length,
                                   [](const FftRate& r, int v) { return r.length < v; });
  return it != rates_.end() && it->length == length ? &*it : nullptr;
}

int FftTable::length(int target) const {
  const int first = smallest_smooth(target);
  const FftRate* f = find(first);
  if (!f) return next_235_even(target);
  const double first_cost = first * f->ns_per_point;
  int best = first;
  double best_cost = first_cost;
  for (const FftRate* r = f + 1; r != rates_.data() + rates_.size(); ++r) {
    if (r->length > target + target / 5) break;
    const double cost = r->length * r->ns_per_point;
    if (cost < best_cost) {
      best = r->length;
      best_cost = cost;
    }
  }
  return best_cost <= 0.75 * first_cost ? best : first;
}

int fft_length(int target, const FftTable* table) {
  return table ? table->length(target) : next_235_even(target);
}

}  // namespace pmc::seqsim

namespace pmc::seqsim::detail {

// Rows are padded in memory so that consecutive rows start 15 cache lines apart modulo 4 KiB (or
// −15), the offset that was fastest when measured: bench_seqsim BM_GatherInOrder, 8 bases, Mx =
// 640, every pitch 640–671 twice — 655 and 657 gave 3.1–3.2 M samples/s, as did Mx = 625 unpadded
// (rows −15 lines apart), most others 2.2–2.7, and 640 itself (rows a whole 4 KiB apart) 2.2. A
// model of the L1's sets (rows 7 lines apart, 647) was no better than the rest, so the rule is the
// measured one: the pitch in [mx, mx + min(32, mx/10)] whose row offset is nearest to ±15 lines
// (ties: the shortest). Memory only: the FFT length and the arithmetic do not change.
int row_pitch(int mx, int bases) {
  const long point = 8L * bases, page = 4096, target = 15L * 64;
  int best = mx;
  long best_miss = page;
  for (int px = mx; px <= mx + std::min(32, mx / 10); ++px) {
    const long offset = px * point % page;
    const long miss = std::min(std::labs(offset - target), std::labs(offset - (page - target)));
    if (miss < best_miss) {
      best_miss = miss;
      best = px;
    }
  }
  return best;
}

}  // namespace pmc::seqsim::detail
