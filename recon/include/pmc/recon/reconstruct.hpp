#pragma once
// Cartesian FFT reconstruction with the centred-index conventions of docs/CONVENTIONS.md:
// k sample n sits at (n − N/2)/FOV and image voxel i at (i − N/2)·Δ, so voxel N/2 is the FOV
// centre. Output geometry is the scanner frame S at the reference orientation (the first
// acquired line's read/phase/slice directions and FOV centre).
//
// Scaling: image = (1 / (Nro·Ny·Nz·ΔV)) Σ_k s(k) e^{+i2πk·x}, the inverse of the Riemann sum
// s(k) = Σ_x m(x) e^{−i2πk·x} ΔV, so a uniform object of density ρ reconstructs to ρ (per coil,
// times that coil's sensitivity).
#include <complex>
#include <string>
#include <vector>

#include "pmc/recon/image.hpp"
#include "pmc/recon/kspace.hpp"

namespace pmc::recon {

struct ComplexImage3 {
  std::array<int, 3> n{0, 0, 0};
  Eigen::Vector3d spacing_mm{1, 1, 1};
  Eigen::Vector3d origin_mm{0, 0, 0};
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();
  std::vector<std::complex<float>> data;  // i fastest, as Image3

  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(n[0]) * (std::size_t(j) + std::size_t(n[1]) * k);
  }
  std::complex<float> at(int i, int j, int k) const { return data[index(i, j, k)]; }
};

// The geometry (n, spacing, origin, direction; no data) of the reconstruction of ks.
Image3 recon_geometry(const KSpace& ks);

// One complex image per coil, readout oversampling removed (central nx of nro).
std::vector<ComplexImage3> reconstruct_coils(const KSpace& ks);

// Sum-of-squares coil combination sqrt(Σ_c |m_c|²), oversampling removed, in scanner mm.
Image3 reconstruct_sos(const KSpace& ks);

// Lines of the ny×nz grid that no acquisition filled (they reconstruct as zeros), and lines
// filled more than once (the last acquisition wins).
struct Coverage {
  std::size_t missing = 0;
  std::size_t duplicates = 0;
};
Coverage coverage(const KSpace& ks);

// Plans the transform for ks's grid with FFTW_MEASURE (seconds, once) and saves the wisdom to
// the user cache, so later processes get the measured plan without measuring.
void measure_fft_plan(const KSpace& ks);

}  // namespace pmc::recon
