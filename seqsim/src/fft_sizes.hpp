#pragma once
// Oversampled FFT lengths chosen for speed, not only size: FFTW's estimated plans (the engine plans
// with FFTW_ESTIMATE: no timing, so the same plans and the same bits on every run) run 5× slower on
// some 2,3,5-smooth lengths than on a neighbour a few percent longer (675: 4.4 ns a point,
// 768: 1.0, measured by bench/bench_fft_sizes with the pruned passes' plans). A pass's cost is its
// length × that rate, times a count of columns that does not depend on the length (the fine
// grid's), so each axis takes the length in [target, 1.2·target] of lowest length × rate — but only
// when that saves at least a quarter over the smallest length (a longer axis costs grid memory,
// which can split the coils into more chunks and so more gathers).
namespace pmc::seqsim::detail {

int fast_fft_size(int n);  // the length the oversampled grid takes for an axis of at least n
// Points per x row in memory for a grid of Mx points a row and `bases` interleaved bases
// (Nufft3::pitch): in [mx, mx + min(32, mx/10)], see fft_sizes.cpp.
int row_pitch(int mx, int bases);

}  // namespace pmc::seqsim::detail
