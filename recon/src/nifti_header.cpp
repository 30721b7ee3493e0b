#include "nifti_header.hpp"

#include <algorithm>
#include <cstring>

namespace pmc::recon::detail {

int nifti_type_bytes(int16_t datatype) {
  switch (datatype) {
    case kUint8:
    case kInt8:
      return 1;
    case kInt16:
    case kUint16:
      return 2;
    case kInt32:
    case kUint32:
    case kFloat32:
      return 4;
    case kFloat64:
    case kInt64:
    case kUint64:
      return 8;
    default:
      return 0;
  }
}

namespace {
template <typename T>
void swap_value(T& v) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  std::reverse(b, b + sizeof(T));
  std::memcpy(&v, b, sizeof(T));
}
template <typename T, std::size_t N>
void swap_array(T (&a)[N]) {
  for (auto& v : a) swap_value(v);
}
}  // namespace

void byteswap_header(Nifti1Header& h) {
  swap_value(h.sizeof_hdr);
  swap_value(h.extents);
  swap_value(h.session_error);
  swap_array(h.dim);
  swap_value(h.intent_p1);
  swap_value(h.intent_p2);
  swap_value(h.intent_p3);
  swap_value(h.intent_code);
  swap_value(h.datatype);
  swap_value(h.bitpix);
  swap_value(h.slice_start);
  swap_array(h.pixdim);
  swap_value(h.vox_offset);
  swap_value(h.scl_slope);
  swap_value(h.scl_inter);
  swap_value(h.slice_end);
  swap_value(h.cal_max);
  swap_value(h.cal_min);
  swap_value(h.slice_duration);
  swap_value(h.toffset);
  swap_value(h.glmax);
  swap_value(h.glmin);
  swap_value(h.qform_code);
  swap_value(h.sform_code);
  swap_value(h.quatern_b);
  swap_value(h.quatern_c);
  swap_value(h.quatern_d);
  swap_value(h.qoffset_x);
  swap_value(h.qoffset_y);
  swap_value(h.qoffset_z);
  swap_array(h.srow_x);
  swap_array(h.srow_y);
  swap_array(h.srow_z);
}

}  // namespace pmc::recon::detail
