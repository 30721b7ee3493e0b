#pragma once
// Bulk reading of an ISMRMRD file's acquisitions straight through HDF5, many per H5Dread.
// ISMRMRD::Dataset::readAcquisition re-opens the dataset and converts its type for every
// single acquisition (0.8 s CPU for a fig9 file here); this reads the same records in chunks.
#include <complex>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "pmc/recon/kspace.hpp"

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

// One open HDF5 file, closed with it. Opened from a path, or from an in-memory file image (HDF5's
// core driver with H5Pset_file_image: the bytes are copied once, nothing touches the disk).
class H5File {
 public:
  static H5File open(const std::string& path);
  static H5File open_image(const void* data, std::size_t size);
  static H5File adopt(std::int64_t id, const char* what);  // an id from H5Fcreate/H5Fopen
  H5File(H5File&& o) noexcept : id_(o.id_) { o.id_ = -1; }
  H5File& operator=(H5File&&) = delete;
  H5File(const H5File&) = delete;
  ~H5File();
  std::int64_t id() const { return id_; }  // hid_t

 private:
  explicit H5File(std::int64_t id) : id_(id) {}
  std::int64_t id_;
};

// The XML header, `group`/xml: one string (variable- or fixed-length, as libismrmrd writes it),
// at most kMaxHeaderBytes. Throws std::runtime_error on a missing, non-string, multi-element or
// oversized dataset. Read through HDF5 directly: libismrmrd's own readers crash on some corrupt
// files (docs/RELIABILITY.md, bug 1), so the reader calls no libismrmrd file function at all.
inline constexpr std::size_t kMaxHeaderBytes = 16u << 20;
std::string read_header_xml(const H5File& file, const std::string& group);

// Calls visit(index, head, samples, count) for every acquisition of `group`/data in file order;
// samples are channel-major complex floats, count of them. Throws std::runtime_error with
// the HDF5 message on a read failure (the caller translates it).
using AcqVisitor =
    std::function<void(std::uint32_t, const AcqHead&, const std::complex<float>*, std::size_t)>;
void for_each_acquisition(const H5File& file, const std::string& group, const AcqVisitor& visit);
// Number of acquisitions in `group`/data, read from its dataspace with our own checks (libismrmrd's
// getNumberOfAcquisitions() dereferences a failed malloc on a corrupt dataspace). Throws
// std::runtime_error on a missing, non-1-D or absurd dataspace.
std::uint64_t count_acquisitions(const H5File& file, const std::string& group);

// One acquisition for write_image: its head and its channel-major samples.
struct AcqRecord {
  AcqHead head;
  std::vector<std::complex<float>> samples;
};
// An in-memory HDF5 file (HDF5's core driver, nothing on disk) with `group`/xml (one
// variable-length string, as libismrmrd writes it) and `group`/data (acquisitions of the AcqHead
// members under ISMRMRD's names, samples as vlen {real, imag}, chunked and resizable): what the
// reader reads. set() rewrites both in place, so one file serves many inputs (the fuzzer's); the
// file stays open for reading through file(), and image() is its bytes as a file image.
class ImageWriter {
 public:
  explicit ImageWriter(const std::string& group = "/dataset");
  ~ImageWriter();
  ImageWriter(const ImageWriter&) = delete;
  ImageWriter& operator=(const ImageWriter&) = delete;
  void set(const std::string& xml, const std::vector<AcqRecord>& acqs);
  const H5File& file() const { return file_; }
  std::vector<unsigned char> image() const;

 private:
  void close_ids();
  H5File file_;
  std::int64_t xml_ = -1, data_ = -1, str_ = -1, rec_ = -1, dxpl_ = -1;  // hid_t
};

// The reader on a file already open (read_ismrmrd and read_ismrmrd_image open theirs): the same
// checks and messages, `name` standing for the file.
KSpace read_open_file(const H5File& file, const std::string& name);

}  // namespace pmc::recon::detail
