#pragma once
// The numeric limits that more than one part of pmcsim checks — the CLI (cli/cmd_*.cpp), the
// libraries (seqsim's engine, phantoms) and reproduce's cost model (cli/experiments/engine_cost.*)
// — defined once, so that a value one of them accepts no other rejects. Each range is 1..max.
#include <string>

namespace pmc::core {

// Receive channels (coil elements) of a simulated scan. The engine itself has no channel limit: it
// splits the channels into chunks of at most 32 coils (the gather reads ≤ 64 interleaved values a
// tap, 32 coils × the 2 readout segments around a sample; seqsim chunk_layout) and runs the
// chunks in turn within its grid memory budget, so it is memory that bounds the count: the
// k-space, its raw file and recon's copy each hold lines × channels × readout samples × 8 bytes —
// fig8's 14592 lines × 512 samples take 60 MB a channel, 3.8 GB at 64 channels, and recon's
// per-coil images (256 × 228 × 64 complex) 30 MB a channel more. 64 channels keep a fig8 scan and
// its recon within a workstation's memory, and are the largest receive array of clinical head
// coils; phantoms::ScannerGeometry::defaults places that many loops on its ring.
inline constexpr int kMaxCoils = 64;

// Reconstructed matrix size per axis (protocol matrix, phantom raster). The read axis times the
// readout oversampling (≤ 4) stays within ISMRMRD's 16-bit sample count (4·4096 ≤ 65535), every
// axis within NIfTI-1's 16-bit dimensions, and a protocol's phase × partition lines (≤ 2^24)
// within the int TR index.
inline constexpr int kMaxMatrix = 4096;

// Worker threads of a scan or of reproduce (the engine's parallel passes): a sanity bound; each
// worker holds its own FFT pass buffers, so threads beyond the cores only cost memory.
inline constexpr int kMaxThreads = 64;

// Readout time segments (b0 / t2star phase along the readout, linear in time between segments):
// each is one more oversampled grid per coil; 4 give 3.8e-3 against the exact phase, so 64 is far
// past any accuracy gain.
inline constexpr int kMaxReadoutSegments = 64;

// Sub-samples per axis of a phantom raster voxel (ss³ samples a voxel: 4096 at 16).
inline constexpr int kMaxRasterSupersample = 16;

// "1..max", the range text of the messages.
inline std::string range_text(int max) { return "1.." + std::to_string(max); }

}  // namespace pmc::core
