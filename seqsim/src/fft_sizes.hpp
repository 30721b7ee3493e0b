#pragma once
// The oversampled grid's memory layout; its FFT lengths are pmc/seqsim/fft_table.hpp's.
namespace pmc::seqsim::detail {

// Points per x row in memory for a grid of Mx points a row and `bases` interleaved bases
// (Nufft3::pitch): in [mx, mx + min(32, mx/10)], see fft_sizes.cpp.
int row_pitch(int mx, int bases);

}  // namespace pmc::seqsim::detail
