#pragma once
// The FFT length of each axis of the NUFFT's oversampled grid (docs/engine.md, FFT lengths).
//
// By default a rule: the smallest even 2,3,5-smooth length at least the axis's target σ·n (and 2W),
// as FINUFFT's next235even. It depends on nothing but the target, so every machine simulates on
// the same grid. FFTW's estimated plans (the engine plans with FFTW_ESTIMATE: no timing, so the
// same plans on every run) are up to 5× slower a point on some such lengths than on a neighbour a
// few percent longer; a table of FFTW's speed per length, measured by bench_fft_sizes on the
// machine that runs the scans and named at run time (`pmcsim scan --fft-table FILE`), makes each
// axis take instead the length in [target, 1.2·target] of lowest length × rate, when that saves at
// least a quarter over the smallest 2,3,5-smooth length (a longer axis costs grid memory, which
// can split the coils into more chunks and so more gathers).
#include <string>
#include <vector>

namespace pmc::seqsim {

// The smallest even n' ≥ n (and ≥ 2) whose only prime factors are 2, 3 and 5.
int next_235_even(int n);

struct FftRate {
  int length = 0;
  double ns_per_point = 0;  // FFTW's time for one transform of this length, per point
};

// FFTW's speed per length. File format (written by bench_fft_sizes, read by read()): CSV, lines
// starting with '#' and blank lines ignored, the header `length,ns_per_point`, then one row per
// length: strictly increasing 2,3,5-smooth lengths in 1..kMaxLength, each rate a finite number > 0.
class FftTable {
 public:
  static constexpr int kMaxLength = 1 << 20;
  static constexpr const char* kHeader = "length,ns_per_point";

  // Throws bad_input naming `source`, the row, the value and what was expected.
  explicit FftTable(std::vector<FftRate> rates, std::string source = "fft table");
  // Throws bad_input "fft table PATH:LINE: ..." (or "fft table PATH: ...") on a bad file.
  static FftTable read(const std::string& path);
  // Writes the file format above (comment lines first, each prefixed with "# "). Throws
  // runtime_failure when the file cannot be written.
  void write(const std::string& path, const std::vector<std::string>& comments = {}) const;

  // The length for an axis of at least `target` points: among the 2,3,5-smooth lengths in
  // [target, target + target/5] that the table lists, the one of lowest length × rate if that is
  // at most 3/4 of the smallest such length's; the smallest otherwise. Where the table does not
  // list the smallest 2,3,5-smooth length ≥ target, it says nothing there: the rule
  // (next_235_even).
  int length(int target) const;
  const std::vector<FftRate>& rates() const { return rates_; }
  const std::string& source() const { return source_; }

 private:
  const FftRate* find(int length) const;
  std::vector<FftRate> rates_;
  std::string source_;
};

// The length of an axis that needs at least `target` points: the table's choice, or the rule
// (next_235_even) when table is null.
int fft_length(int target, const FftTable* table);

}  // namespace pmc::seqsim
