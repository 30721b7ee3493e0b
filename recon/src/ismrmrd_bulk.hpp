#pragma once
// Bulk reading of an ISMRMRD file's acquisitions straight through HDF5, many per H5Dread.
// ISMRMRD::Dataset::readAcquisition re-opens the dataset and converts its type for every
// single acquisition (0.8 s CPU for a fig9 file here); this reads the same records in chunks.
#include <complex>
#include <cstdint>
#include <functional>
#include <string>

namespace pmc::recon::detail {

// The acquisition-header fields recon uses, under ISMRMRD's own member names.
struct AcqHead {
  std::uint64_t flags;
  std::uint32_t scan_counter;
  std::uint32_t acquisition_time_stamp;
  std::uint16_t number_of_samples;
  std::uint16_t active_channels;
  float sample_time_us;
  float position[3];
  float read_dir[3];
  float phase_dir[3];
  float slice_dir[3];
  std::uint16_t kspace_encode_step_1;
  std::uint16_t kspace_encode_step_2;
  float user_float[8];
};

// Calls visit(index, head, samples, count) for every acquisition of `group`/data in file order;
// samples are channel-major complex floats, count of them. Throws std::runtime_error with
// the HDF5 message on a read failure (the caller translates it).
using AcqVisitor =
    std::function<void(std::uint32_t, const AcqHead&, const std::complex<float>*, std::size_t)>;
void for_each_acquisition(const std::string& path, const std::string& group,
                          const AcqVisitor& visit);
// Number of acquisitions in `group`/data, read from its dataspace with our own checks (libismrmrd's
// getNumberOfAcquisitions() dereferences a failed malloc on a corrupt dataspace). Throws
// std::runtime_error on a missing, non-1-D or absurd dataspace.
std::uint64_t count_acquisitions(const std::string& path, const std::string& group);

}  // namespace pmc::recon::detail
