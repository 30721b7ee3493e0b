#include "ismrmrd_bulk.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstddef>
#include <cstring>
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

// Data-transfer properties with a 64 KiB type-conversion buffer instead of HDF5's 1 MiB default
// (allocated and zeroed on every H5Dread/H5Dwrite): larger requests are converted in passes of
// the buffer's size, and a small file's read is not dominated by zeroing a megabyte twice.
hid_t make_transfer_properties() {
  const hid_t dxpl = H5Pcreate(H5P_DATASET_XFER);
  if (dxpl < 0 || H5Pset_buffer(dxpl, 64 << 10, nullptr, nullptr) < 0)
    throw std::runtime_error("HDF5: cannot make transfer properties");
  return dxpl;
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

H5File H5File::adopt(std::int64_t id, const char* what) {
  if (id < 0) throw std::runtime_error(std::string("HDF5: cannot ") + what);
  return H5File(id);
}

H5File H5File::open(const std::string& path) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors come back as return codes, not prints
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) throw std::runtime_error("HDF5: cannot open the file");
  return H5File(id);
}

H5File H5File::open_image(const void* data, std::size_t size) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  if (size == 0) throw std::runtime_error("HDF5: empty file image");
  Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "make file access properties");
  if (H5Pset_fapl_core(fapl, 1 << 16, 0) < 0 ||
      H5Pset_file_image(fapl, const_cast<void*>(data), size) < 0)
    throw std::runtime_error("HDF5: cannot set the file image");
  const hid_t id = H5Fopen("file image", H5F_ACC_RDONLY, fapl);
  if (id < 0) throw std::runtime_error("HDF5: cannot open the file image");
  return H5File(id);
}

H5File::~H5File() {
  if (id_ >= 0) H5Fclose(hid_t(id_));
}

std::string read_header_xml(const H5File& file, const std::string& group) {
  Hid ds(H5Dopen2(hid_t(file.id()), (group + "/xml").c_str(), H5P_DEFAULT), H5Dclose,
         ("open " + group + "/xml").c_str());
  Hid type(H5Dget_type(ds), H5Tclose, "get the header type");
  if (H5Tget_class(type) != H5T_STRING)
    throw std::runtime_error("HDF5: the header " + group + "/xml is not a string");
  Hid space(H5Dget_space(ds), H5Sclose, "get the header space");
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  if (n != 1)
    throw std::runtime_error("HDF5: the header " + group + "/xml holds " + std::to_string(n) +
                             " strings, expected 1");
  const htri_t variable = H5Tis_variable_str(type);
  if (variable < 0) throw std::runtime_error("HDF5: unreadable header type");
  if (variable) {
    Hid mem(H5Tcopy(H5T_C_S1), H5Tclose, "make string type");
    if (H5Tset_size(mem, H5T_VARIABLE) < 0) throw std::runtime_error("HDF5: string type");
    char* p = nullptr;
    Hid dxpl(make_transfer_properties(), H5Pclose, "make transfer properties");
    if (H5Dread(ds, mem, H5S_ALL, H5S_ALL, dxpl, &p) < 0)
      throw std::runtime_error("HDF5: reading the header failed (truncated or corrupt file)");
    std::string xml;
    if (p) {
      const std::size_t len = strnlen(p, kMaxHeaderBytes + 1);
      if (len <= kMaxHeaderBytes) xml.assign(p, len);
      H5Dvlen_reclaim(mem, space, H5P_DEFAULT, &p);
      if (len > kMaxHeaderBytes) throw std::runtime_error("HDF5: the header exceeds 16 MiB");
    }
    return xml;
  }
  const std::size_t size = H5Tget_size(type);
  if (size == 0 || size > kMaxHeaderBytes)
    throw std::runtime_error("HDF5: the header's size " + std::to_string(size) +
                             " is not in 1..16 MiB");
  Hid mem(H5Tcopy(H5T_C_S1), H5Tclose, "make string type");
  if (H5Tset_size(mem, size) < 0) throw std::runtime_error("HDF5: string type");
  std::string xml(size, '\0');
  Hid dxpl(make_transfer_properties(), H5Pclose, "make transfer properties");
  if (H5Dread(ds, mem, H5S_ALL, H5S_ALL, dxpl, xml.data()) < 0)
    throw std::runtime_error("HDF5: reading the header failed (truncated or corrupt file)");
  xml.resize(strnlen(xml.data(), size));
  return xml;
}

std::uint64_t count_acquisitions(const H5File& file, const std::string& group) {
  Hid ds(H5Dopen2(hid_t(file.id()), (group + "/data").c_str(), H5P_DEFAULT), H5Dclose,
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

void for_each_acquisition(const H5File& file, const std::string& group, const AcqVisitor& visit) {
  Hid ds(H5Dopen2(hid_t(file.id()), (group + "/data").c_str(), H5P_DEFAULT), H5Dclose,
         ("open " + group + "/data").c_str());
  Hid space(H5Dget_space(ds), H5Sclose, "get the data space");
  if (H5Sget_simple_extent_ndims(space) != 1)
    throw std::runtime_error("HDF5: acquisition data is not 1-D");
  hsize_t total = 0;
  H5Sget_simple_extent_dims(space, &total, nullptr);
  const bool float_pairs = file_stores_float_pairs(ds);
  Hid rec(make_record_type(float_pairs), H5Tclose, "make record type");
  Hid dxpl(make_transfer_properties(), H5Pclose, "make transfer properties");
  constexpr hsize_t kChunk = 512;
  std::vector<Record> buf(kChunk);
  for (hsize_t start = 0; start < total; start += kChunk) {
    hsize_t count = std::min(kChunk, total - start);
    Hid mem(H5Screate_simple(1, &count, nullptr), H5Sclose, "make memory space");
    if (H5Sselect_hyperslab(space, H5S_SELECT_SET, &start, nullptr, &count, nullptr) < 0)
      throw std::runtime_error("HDF5: cannot select acquisitions");
    // Zeroed first: a read that fails part-way leaves the sequences it had already converted
    // allocated, and reclaiming them must not touch the previous chunk's freed pointers.
    std::fill(buf.begin(), buf.end(), Record{});
    if (H5Dread(ds, rec, mem, space, dxpl, buf.data()) < 0) {
      H5Dvlen_reclaim(rec, mem, H5P_DEFAULT, buf.data());
      throw std::runtime_error("HDF5: reading acquisitions " + std::to_string(start) + ".." +
                               std::to_string(start + count - 1) +
                               " failed (truncated or corrupt file)");
    }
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

namespace {

H5File create_in_memory() {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "make file access properties");
  if (H5Pset_fapl_core(fapl, 1 << 16, 0) < 0) throw std::runtime_error("HDF5: core driver");
  return H5File::adopt(H5Fcreate("file image", H5F_ACC_TRUNC, H5P_DEFAULT, fapl),
                       "create the file image");
}

}  // namespace

ImageWriter::ImageWriter(const std::string& group) : file_(create_in_memory()) {
  Hid grp(H5Gcreate2(hid_t(file_.id()), group.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
          H5Gclose, "create the group");
  try {
    str_ = H5Tcopy(H5T_C_S1);
    if (str_ < 0 || H5Tset_size(hid_t(str_), H5T_VARIABLE) < 0)
      throw std::runtime_error("HDF5: string type");
    const hsize_t one = 1;
    Hid xml_space(H5Screate_simple(1, &one, nullptr), H5Sclose, "make header space");
    xml_ = H5Dcreate2(grp, "xml", hid_t(str_), xml_space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (xml_ < 0) throw std::runtime_error("HDF5: create the header");
    rec_ = make_record_type(false);
    const hsize_t zero = 0, unlimited = H5S_UNLIMITED, chunk = 64;
    Hid data_space(H5Screate_simple(1, &zero, &unlimited), H5Sclose, "make data space");
    Hid dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "make dataset properties");
    if (H5Pset_chunk(dcpl, 1, &chunk) < 0) throw std::runtime_error("HDF5: chunk size");
    data_ = H5Dcreate2(grp, "data", hid_t(rec_), data_space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    if (data_ < 0) throw std::runtime_error("HDF5: create the acquisitions");
    dxpl_ = make_transfer_properties();
  } catch (...) {
    close_ids();
    throw;
  }
}

ImageWriter::~ImageWriter() { close_ids(); }

void ImageWriter::close_ids() {
  if (xml_ >= 0) H5Dclose(hid_t(xml_));
  if (data_ >= 0) H5Dclose(hid_t(data_));
  if (str_ >= 0) H5Tclose(hid_t(str_));
  if (rec_ >= 0) H5Tclose(hid_t(rec_));
  if (dxpl_ >= 0) H5Pclose(hid_t(dxpl_));
  xml_ = data_ = str_ = rec_ = dxpl_ = -1;
}

void ImageWriter::set(const std::string& xml, const std::vector<AcqRecord>& acqs) {
  const char* p = xml.c_str();
  if (H5Dwrite(hid_t(xml_), hid_t(str_), H5S_ALL, H5S_ALL, hid_t(dxpl_), &p) < 0)
    throw std::runtime_error("HDF5: write the header");
  const hsize_t n = acqs.size();
  if (H5Dset_extent(hid_t(data_), &n) < 0) throw std::runtime_error("HDF5: resize the data");
  if (n == 0) return;
  std::vector<Record> buf(acqs.size());
  for (std::size_t i = 0; i < acqs.size(); ++i) {
    buf[i].head = acqs[i].head;
    buf[i].data.len = acqs[i].samples.size();
    buf[i].data.p = const_cast<std::complex<float>*>(acqs[i].samples.data());
  }
  if (H5Dwrite(hid_t(data_), hid_t(rec_), H5S_ALL, H5S_ALL, hid_t(dxpl_), buf.data()) < 0)
    throw std::runtime_error("HDF5: write the acquisitions");
}

std::vector<unsigned char> ImageWriter::image() const {
  const hid_t f = hid_t(file_.id());
  if (H5Fflush(f, H5F_SCOPE_GLOBAL) < 0) throw std::runtime_error("HDF5: flush the image");
  const ssize_t size = H5Fget_file_image(f, nullptr, 0);
  if (size <= 0) throw std::runtime_error("HDF5: get the image size");
  std::vector<unsigned char> image(static_cast<std::size_t>(size));
  if (H5Fget_file_image(f, image.data(), image.size()) != size)
    throw std::runtime_error("HDF5: get the image");
  return image;
}

}  // namespace pmc::recon::detail
