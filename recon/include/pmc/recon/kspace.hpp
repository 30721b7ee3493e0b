#pragma once
// Raw Cartesian k-space as read from an ISMRMRD file in the layout of docs/CONVENTIONS.md.
// Directions and positions here are in the SCANNER frame S (converted from the file's LPS).
#include <Eigen/Core>
#include <complex>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "pmc/core/huge_pages.hpp"

namespace pmc::recon {

// The samples on huge pages (pmc/core/huge_pages.hpp): first-touch page faults on 4 KiB pages
// cost more than the FFT (0.65 s CPU per 240 MB; 0.2-0.38 s with huge pages;
// docs/performance.md). Throws std::bad_alloc when the memory is not there.
using SampleVector = std::vector<std::complex<float>, core::HugePageAllocator<std::complex<float>>>;

struct KSpaceLine {
  int step1 = 0;                       // phase-encode index j (idx.kspace_encode_step_1), 0..ny-1
  int step2 = 0;                       // partition index p (idx.kspace_encode_step_2), 0..nz-1
  std::uint32_t scan_counter = 0;      // TR index ℓ
  std::uint32_t time_stamp_ticks = 0;  // acquisition_time_stamp, 2.5 ms ticks
  double echo_time_s = 0;              // user_float[0]: echo time in scan seconds
  std::uint64_t flags = 0;
  Eigen::Vector3d read_dir_s{1, 0, 0};  // columns of G·P in S
  Eigen::Vector3d phase_dir_s{0, 1, 0};
  Eigen::Vector3d slice_dir_s{0, 0, 1};
  Eigen::Vector3d position_mm_s{0, 0, 0};  // FOV centre in S
};

struct KSpace {
  int nro = 0;  // readout samples per line (2·nx)
  int nx = 0;   // reconstructed readout matrix
  int ny = 0;   // phase-encode lines
  int nz = 0;   // partitions
  int ncoils = 0;
  Eigen::Vector3d fov_mm{0, 0, 0};  // reconstructed FOV (FOVx, FOVy, FOVz)
  double tr_ms = 0, te_ms = 0, flip_angle_deg = 0;
  double dwell_us = 0;  // sample_time_us of the first line
  std::vector<KSpaceLine> lines;
  // Samples, line-major then ISMRMRD's channel-major: data[(line·ncoils + c)·nro + n].
  SampleVector data;

  std::complex<float>* line_data(std::size_t line, int coil) {
    return data.data() + (line * std::size_t(ncoils) + std::size_t(coil)) * std::size_t(nro);
  }
  const std::complex<float>* line_data(std::size_t line, int coil) const {
    return data.data() + (line * std::size_t(ncoils) + std::size_t(coil)) * std::size_t(nro);
  }
  Eigen::Vector3d voxel_mm() const { return {fov_mm.x() / nx, fov_mm.y() / ny, fov_mm.z() / nz}; }
};

// Reads an ISMRMRD HDF5 file (group /dataset). Throws pmc::Error (bad input) naming the file, the
// acquisition index and the field when the file is missing, unreadable, or inconsistent with its
// header's encoding (sizes, counters out of the encoding limits, sample/coil counts).
// The header and acquisitions are read through HDF5 with pmcsim's own checks; no libismrmrd file
// function is called (the XML is parsed by ISMRMRD::deserialize).
KSpace read_ismrmrd(const std::string& path);
// The same from an in-memory HDF5 file image of `size` bytes (copied; nothing touches the disk);
// `name` stands for the file in messages.
KSpace read_ismrmrd_image(const void* data, std::size_t size, const std::string& name);

// Checks a KSpace for internal consistency (sizes, counters); `what` prefixes the messages.
void validate_kspace(const KSpace& ks, const std::string& what);

}  // namespace pmc::recon
