#include "pmc/seqsim/raw_writer.hpp"

#include <hdf5.h>
#include <ismrmrd/dataset.h>
#include <ismrmrd/ismrmrd.h>
#include <ismrmrd/xml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "pmc/core/error.hpp"

namespace pmc::seqsim {
namespace {

ISMRMRD::EncodingSpace space(int nx, int ny, int nz, const Eigen::Vector3d& fov) {
  ISMRMRD::EncodingSpace s;
  s.matrixSize =
      ISMRMRD::MatrixSize(static_cast<unsigned short>(nx), static_cast<unsigned short>(ny),
                          static_cast<unsigned short>(nz));
  s.fieldOfView_mm = {float(fov.x()), float(fov.y()), float(fov.z())};
  return s;
}

ISMRMRD::Limit limit(int n) {
  return ISMRMRD::Limit(0, static_cast<unsigned short>(n - 1), static_cast<unsigned short>(n / 2));
}

std::string header_xml(const ScanPlan& plan, const KSpace& ks, const RawInfo& info,
                       const std::string& incomplete) {
  const Protocol& p = plan.protocol;
  ISMRMRD::IsmrmrdHeader h;
  ISMRMRD::AcquisitionSystemInformation sys;
  sys.systemVendor = std::string("pmcsim");
  sys.systemFieldStrength_T = 3.0f;
  sys.receiverChannels = static_cast<unsigned short>(ks.n_coils);
  h.acquisitionSystemInformation = sys;
  h.experimentalConditions.H1resonanceFrequency_Hz = 127728000;
  ISMRMRD::Encoding e;
  const Eigen::Vector3d fov = p.fov_mm();
  e.encodedSpace = space(p.n_readout(), p.matrix[1], p.matrix[2],
                         {p.readout_oversampling * fov.x(), fov.y(), fov.z()});
  e.reconSpace = space(p.matrix[0], p.matrix[1], p.matrix[2], fov);
  e.encodingLimits.kspace_encoding_step_0 = limit(p.n_readout());
  e.encodingLimits.kspace_encoding_step_1 = limit(p.matrix[1]);
  e.encodingLimits.kspace_encoding_step_2 = limit(p.matrix[2]);
  e.encodingLimits.slice = ISMRMRD::Limit(0, 0, 0);
  e.trajectory = ISMRMRD::TrajectoryType::CARTESIAN;
  h.encoding.push_back(e);
  ISMRMRD::SequenceParameters seq;
  seq.TR = std::vector<float>{float(p.tr_ms)};
  seq.TE = std::vector<float>{float(p.te_ms)};
  seq.flipAngle_deg = std::vector<float>{float(p.flip_deg)};
  seq.sequence_type = std::string("RF-spoiled 3D GRE");
  h.sequenceParameters = seq;
  ISMRMRD::UserParameters up;
  auto str = [&](const char* name, const std::string& v) {
    up.userParameterString.push_back({name, v});
  };
  str("protocol", p.name);
  str("line_order", to_string(p.line_order));
  str("phantom", info.phantom);
  str("motion", info.motion);
  str("correction", info.correction);
  str("effects", info.effects);
  up.userParameterLong.push_back({"seed", long(info.seed)});
  if (info.noise_seed) up.userParameterLong.push_back({"noise_seed", long(*info.noise_seed)});
  up.userParameterDouble.push_back({"snr", info.snr});
  up.userParameterDouble.push_back({"noise_sd", ks.noise_sd});
  up.userParameterDouble.push_back({"bandwidth_hz_per_pixel", p.bandwidth_hz_per_pixel});
  up.userParameterDouble.push_back({"slab_mm", p.slab_mm});
  // Only when not the defaults: with the defaults the header has none of them.
  if (p.slab_edge_mm > 0) up.userParameterDouble.push_back({"slab_edge_mm", p.slab_edge_mm});
  if (p.start != SpinStart::steady) str("start", to_string(p.start));
  if (p.dummy_trs > 0) up.userParameterLong.push_back({"dummy_trs", long(p.dummy_trs)});
  if (info.dof != 3) up.userParameterLong.push_back({"dof", long(info.dof)});
  if (!incomplete.empty()) str("incomplete", incomplete);
  h.userParameters = up;
  std::ostringstream xml;
  ISMRMRD::serialize(h, xml);
  return xml.str();
}

void set_dir(float (&dst)[3], const Eigen::Vector3d& v_scanner) {
  const Eigen::Vector3d l = lps_from_scanner(v_scanner);
  for (int a = 0; a < 3; ++a) dst[a] = float(l[a]);
}

void fill_acquisition(ISMRMRD::Acquisition& acq, const ScanPlan& plan, const LinePlan& l,
                      const KSpace& ks, int index, const RawInfo& info, bool last) {
  const Protocol& p = plan.protocol;
  acq.resize(static_cast<uint16_t>(ks.n_samples), static_cast<uint16_t>(ks.n_coils));
  acq.clearAllFlags();
  acq.scan_counter() = uint32_t(l.tr);
  acq.acquisition_time_stamp() = uint32_t(std::floor(l.t_echo_s / 2.5e-3));
  acq.available_channels() = static_cast<uint16_t>(ks.n_coils);
  acq.center_sample() = static_cast<uint16_t>(p.n_readout() / 2);
  acq.sample_time_us() = float(p.dwell_s() * 1e6);
  set_dir(acq.read_dir(), l.G.col(0));
  set_dir(acq.phase_dir(), l.G.col(1));
  set_dir(acq.slice_dir(), l.G.col(2));
  // The FOV centre the line was acquired at: the reference's, rotated with the gradients and moved
  // by the FOV shift the sequence applied (zero at 3 DOF). Recon takes its geometry from the
  // reference line (the first), whose shift is zero.
  set_dir(acq.position(), l.G * info.fov_centre_mm + l.fov_shift_mm);
  acq.idx().kspace_encode_step_1 = static_cast<uint16_t>(l.phase);
  acq.idx().kspace_encode_step_2 = static_cast<uint16_t>(l.partition);
  acq.user_float()[0] = float(l.t_echo_s);
  if (l.phase == 0) acq.setFlag(ISMRMRD::ISMRMRD_ACQ_FIRST_IN_ENCODE_STEP1);
  if (l.phase == p.matrix[1] - 1) acq.setFlag(ISMRMRD::ISMRMRD_ACQ_LAST_IN_ENCODE_STEP1);
  if (l.partition == 0) acq.setFlag(ISMRMRD::ISMRMRD_ACQ_FIRST_IN_ENCODE_STEP2);
  if (l.partition == p.matrix[2] - 1) acq.setFlag(ISMRMRD::ISMRMRD_ACQ_LAST_IN_ENCODE_STEP2);
  if (last) acq.setFlag(ISMRMRD::ISMRMRD_ACQ_LAST_IN_MEASUREMENT);
  const std::complex<float>* src = ks.line(index);
  std::copy(src, src + size_t(ks.n_coils) * size_t(ks.n_samples), acq.getDataPtr());
}

}  // namespace

void check_writable(const std::string& path) {
  const std::string partial = path + ".partial";
  std::ofstream probe(partial, std::ios::binary | std::ios::trunc);
  if (!probe)
    throw bad_input("output " + path + ": cannot create " + partial +
                    " (directory missing or not writable)");
  probe.close();
  std::remove(partial.c_str());
}

namespace {

void ignore_ismrmrd_error(const char*, int, const char*, int, const char*) {}

// Once per process, before HDF5 is first used here: errors come back as exceptions (the user sees
// one line, not HDF5's and ISMRMRD's stacks), and HDF5 registers no exit-time cleanup. That cleanup
// (H5_term_library → H5F__close_cb) segfaults on a file whose close failed after a write error
// (EFBIG/ENOSPC); every file we write is closed explicitly, so there is nothing left for it to do.
void quiet_hdf5() {
  static const bool once = [] {
    H5dont_atexit();
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    ISMRMRD::ismrmrd_set_error_handler(ignore_ismrmrd_error);
    return true;
  }();
  (void)once;
}

// The innermost cause in an ISMRMRD/HDF5 error stack: the OS error message if there is one
// (e.g. "File too large"), else the first line.
std::string write_cause(const std::string& what) {
  const std::string key = "error message = '";
  const auto k = what.find(key);
  if (k != std::string::npos) {
    const auto end = what.find('\'', k + key.size());
    std::string msg = what.substr(
        k + key.size(), end == std::string::npos ? std::string::npos : end - k - key.size());
    return msg + " (disk full or file size limit?)";
  }
  return what.substr(0, what.find('\n'));
}

// The first plan.lines.size() lines of ks into PATH.partial; renamed to PATH only when complete.
void write_lines(const std::string& path, const ScanPlan& plan, const KSpace& ks,
                 const RawInfo& info, const std::string& incomplete) {
  check_writable(path);
  quiet_hdf5();
  const std::string partial = path + ".partial";
  const int n = int(plan.lines.size());
  try {
    {
      ISMRMRD::Dataset d(partial.c_str(), "dataset", true);
      d.writeHeader(header_xml(plan, ks, info, incomplete));
      ISMRMRD::Acquisition acq;
      for (int i = 0; i < n; ++i) {
        fill_acquisition(acq, plan, plan.lines[size_t(i)], ks, i, info,
                         incomplete.empty() && i == n - 1);
        d.appendAcquisition(acq);
      }
    }
    if (incomplete.empty()) std::filesystem::rename(partial, path);
  } catch (const pmc::Error&) {
    std::remove(partial.c_str());
    throw;
  } catch (const std::exception& e) {
    std::remove(partial.c_str());
    throw runtime_failure("raw writer: cannot write " + partial + ": " + write_cause(e.what()) +
                          "; " + path + " not written");
  }
}

}  // namespace

void write_ismrmrd(const std::string& path, const ScanPlan& plan, const KSpace& ks,
                   const RawInfo& info) {
  if (ks.n_lines != int(plan.lines.size()))
    throw internal_error("raw writer: k-space and plan disagree on the line count");
  write_lines(path, plan, ks, info, "");
}

std::string write_ismrmrd_incomplete(const std::string& path, const ScanPlan& plan,
                                     const KSpace& ks, const RawInfo& info, int lines_planned) {
  const int n = int(plan.lines.size());
  if (n > ks.n_lines && n > 0)
    throw internal_error("raw writer: the plan has more lines than the k-space");
  write_lines(
      path, plan, ks, info,
      "interrupted: " + std::to_string(n) + " of " + std::to_string(lines_planned) + " lines");
  return path + ".partial";
}

}  // namespace pmc::seqsim
