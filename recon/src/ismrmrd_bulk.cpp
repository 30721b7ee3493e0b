#include "ismrmrd_bulk.hpp"

#include <hdf5.h>

#include <cstddef>
#include <stdexcept>
#include <vector>

namespace pmc::recon::detail {
namespace {

// One HDF5 identifier, closed by its own close function.
class Hid {
 public:
  Hid(hid_t id, herr_t (*close)(hid_t), const char* what) : id_(id), close_(close) {
    if (id_ < 0) throw std::runtime_error(std::string("HDF5: cannot ") + what);
  }
  ~Hid() { close_(id_); }
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  operator hid_t() const { return id_; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

struct Record {
  AcqHead head;
  hvl_t data;  // of {real, imag} float pairs
};

void insert(hid_t compound, const char* name, std::size_t offset, hid_t type) {
  if (H5Tinsert(compound, name, offset, type) < 0)
    throw std::runtime_error(std::string("HDF5: type member ") + name);
}

// The memory type: a subset of ISMRMRD's acquisition compound, matched by member name, which
// HDF5 converts from whatever the file stores (members we do not name are skipped).
hid_t make_record_type(bool data_as_floats) {
  const hsize_t three = 3, eight = 8;
  Hid f3(H5Tarray_create2(H5T_NATIVE_FLOAT, 1, &three), H5Tclose, "make float[3]");
  Hid f8(H5Tarray_create2(H5T_NATIVE_FLOAT, 1, &eight), H5Tclose, "make float[8]");
  struct Idx {
    std::uint16_t s1, s2;
  };
  Hid idx(H5Tcreate(H5T_COMPOUND, sizeof(Idx)), H5Tclose, "make idx type");
  insert(idx, "kspace_encode_step_1", offsetof(Idx, s1), H5T_NATIVE_UINT16);
  insert(idx, "kspace_encode_step_2", offsetof(Idx, s2), H5T_NATIVE_UINT16);
  Hid head(H5Tcreate(H5T_COMPOUND, sizeof(AcqHead)), H5Tclose, "make head type");
  insert(head, "flags", offsetof(AcqHead, flags), H5T_NATIVE_UINT64);
  insert(head, "scan_counter", offsetof(AcqHead, scan_counter), H5T_NATIVE_UINT32);
  insert(head, "acquisition_time_stamp", offsetof(AcqHead, acquisition_time_stamp),
         H5T_NATIVE_UINT32);
  insert(head, "number_of_samples", offsetof(AcqHead, number_of_samples), H5T_NATIVE_UINT16);
  insert(head, "active_channels", offsetof(AcqHead, active_channels), H5T_NATIVE_UINT16);
  insert(head, "sample_time_us", offsetof(AcqHead, sample_time_us), H5T_NATIVE_FLOAT);
  insert(head, "position", offsetof(AcqHead, position), f3);
  insert(head, "read_dir", offsetof(AcqHead, read_dir), f3);
  insert(head, "phase_dir", offsetof(AcqHead, phase_dir), f3);
  insert(head, "slice_dir", offsetof(AcqHead, slice_dir), f3);
  insert(head, "idx", offsetof(AcqHead, kspace_encode_step_1), idx);
  insert(head, "user_float", offsetof(AcqHead, user_float), f8);
  Hid cplx(H5Tcreate(H5T_COMPOUND, sizeof(std::complex<float>)), H5Tclose, "make complex type");
  insert(cplx, "real", 0, H5T_NATIVE_FLOAT);
  insert(cplx, "imag", sizeof(float), H5T_NATIVE_FLOAT);
  Hid vlen(H5Tvlen_create(data_as_floats ? H5T_NATIVE_FLOAT : hid_t(cplx)), H5Tclose,
           "make vlen type");
  const hid_t rec = H5Tcreate(H5T_COMPOUND, sizeof(Record));
  if (rec < 0) throw std::runtime_error("HDF5: cannot make record type");
  insert(rec, "head", offsetof(Record, head), head);
  insert(rec, "data", offsetof(Record, data), vlen);
  return rec;
}

// ISMRMRD 1.8 stores samples as vlen {real, imag}; later versions as vlen float pairs.
bool file_stores_float_pairs(hid_t ds) {
  Hid type(H5Dget_type(ds), H5Tclose, "get the acquisition type");
  const int m = H5Tget_member_index(type, "data");
  if (m < 0) throw std::runtime_error("HDF5: acquisitions have no 'data' member");
  Hid member(H5Tget_member_type(type, unsigned(m)), H5Tclose, "get the data member type");
  if (H5Tget_class(member) != H5T_VLEN)
    throw std::runtime_error("HDF5: acquisition 'data' is not variable-length");
  Hid base(H5Tget_super(member), H5Tclose, "get the sample type");
  return H5Tget_class(base) == H5T_FLOAT;
}

static_assert(offsetof(AcqHead, kspace_encode_step_2) ==
              offsetof(AcqHead, kspace_encode_step_1) + 2);

}  // namespace

std::uint64_t count_acquisitions(const std::string& path, const std::string& group) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  Hid file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, "open the file");
  Hid ds(H5Dopen2(file, (group + "/data").c_str(), H5P_DEFAULT), H5Dclose,
         ("open " + group + "/data").c_str());
  Hid space(H5Dget_space(ds), H5Sclose, "get the data space");
  if (H5Sget_simple_extent_ndims(space) != 1)
    throw std::runtime_error("HDF5: acquisition data is not 1-D");
  hsize_t total = 0;
  if (H5Sget_simple_extent_dims(space, &total, nullptr) != 1)
    throw std::runtime_error("HDF5: unreadable data space");
  if (total > (hsize_t(1) << 31)) throw std::runtime_error("HDF5: absurd acquisition count");
  return std::uint64_t(total);
}

void for_each_acquisition(const std::string& path, const std::string& group,
                          const AcqVisitor& visit) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors come back as return codes, not prints
  Hid file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, "open the file");
  Hid ds(H5Dopen2(file, (group + "/data").c_str(), H5P_DEFAULT), H5Dclose,
         ("open " + group + "/data").c_str());
  Hid space(H5Dget_space(ds), H5Sclose, "get the data space");
  if (H5Sget_simple_extent_ndims(space) != 1)
    throw std::runtime_error("HDF5: acquisition data is not 1-D");
  hsize_t total = 0;
  H5Sget_simple_extent_dims(space, &total, nullptr);
  const bool float_pairs = file_stores_float_pairs(ds);
  Hid rec(make_record_type(float_pairs), H5Tclose, "make record type");
  constexpr hsize_t kChunk = 512;
  std::vector<Record> buf(kChunk);
  for (hsize_t start = 0; start < total; start += kChunk) {
    hsize_t count = std::min(kChunk, total - start);
    Hid mem(H5Screate_simple(1, &count, nullptr), H5Sclose, "make memory space");
    if (H5Sselect_hyperslab(space, H5S_SELECT_SET, &start, nullptr, &count, nullptr) < 0)
      throw std::runtime_error("HDF5: cannot select acquisitions");
    if (H5Dread(ds, rec, mem, space, H5P_DEFAULT, buf.data()) < 0)
      throw std::runtime_error("HDF5: reading acquisitions " + std::to_string(start) + ".." +
                               std::to_string(start + count - 1) +
                               " failed (truncated or corrupt file)");
    try {
      for (hsize_t i = 0; i < count; ++i)
        visit(std::uint32_t(start + i), buf[i].head,
              static_cast<const std::complex<float>*>(buf[i].data.p),
              float_pairs ? buf[i].data.len / 2 : buf[i].data.len);
    } catch (...) {
      H5Dvlen_reclaim(rec, mem, H5P_DEFAULT, buf.data());
      throw;
    }
    H5Dvlen_reclaim(rec, mem, H5P_DEFAULT, buf.data());
  }
}

}  // namespace pmc::recon::detail
