#pragma once
// Synthetic raw data for recon tests and benchmarks: exact k-space of point objects in the
// CONVENTIONS sampling, and an ISMRMRD writer (the reference library) for that layout.
#include <ismrmrd/dataset.h>
#include <ismrmrd/ismrmrd.h>
#include <ismrmrd/xml.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "pmc/recon/image.hpp"
#include "pmc/recon/kspace.hpp"

namespace pmc::test {

struct PointObject {
  Eigen::Vector3d x_logical_mm;    // position relative to the FOV centre, along read/phase/slice
  std::complex<double> amplitude;  // integral of the density (signal units × mm³)
};

// k-space (line order phase outer, partition inner) of `points` seen by coils with constant
// complex sensitivities, on the CONVENTIONS grid: k_read = (n − Nro/2)/(2·FOVx), etc.
inline recon::KSpace point_kspace(int nx, int ny, int nz, const Eigen::Vector3d& fov_mm,
                                  const std::vector<PointObject>& points,
                                  const std::vector<std::complex<double>>& coil_sens,
                                  const Eigen::Matrix3d& dirs_s = Eigen::Matrix3d::Identity(),
                                  const Eigen::Vector3d& centre_mm_s = Eigen::Vector3d::Zero()) {
  recon::KSpace ks;
  ks.nx = nx, ks.nro = 2 * nx, ks.ny = ny, ks.nz = nz, ks.ncoils = int(coil_sens.size());
  ks.fov_mm = fov_mm;
  ks.tr_ms = 7.5, ks.te_ms = 3.76, ks.flip_angle_deg = 15, ks.dwell_us = 2500.0 / ks.nro;
  const double two_pi = 2 * std::numbers::pi;
  // Separable phase factors per point and axis.
  std::vector<std::vector<std::complex<double>>> fx(points.size()), fy(points.size()),
      fz(points.size());
  for (std::size_t q = 0; q < points.size(); ++q) {
    const Eigen::Vector3d& x = points[q].x_logical_mm;
    for (int n = 0; n < ks.nro; ++n)
      fx[q].push_back(std::polar(1.0, -two_pi * (n - ks.nro / 2) / (2 * fov_mm.x()) * x.x()));
    for (int j = 0; j < ny; ++j)
      fy[q].push_back(std::polar(1.0, -two_pi * (j - ny / 2) / fov_mm.y() * x.y()));
    for (int p = 0; p < nz; ++p)
      fz[q].push_back(std::polar(1.0, -two_pi * (p - nz / 2) / fov_mm.z() * x.z()));
  }
  for (int j = 0; j < ny; ++j)
    for (int p = 0; p < nz; ++p) {
      recon::KSpaceLine line;
      line.step1 = j, line.step2 = p;
      line.scan_counter = std::uint32_t(j * nz + p);
      line.echo_time_s = line.scan_counter * ks.tr_ms * 1e-3 + ks.te_ms * 1e-3;
      line.time_stamp_ticks = std::uint32_t(std::lround(line.echo_time_s / 2.5e-3));
      line.read_dir_s = dirs_s.col(0), line.phase_dir_s = dirs_s.col(1),
      line.slice_dir_s = dirs_s.col(2);
      line.position_mm_s = centre_mm_s;
      ks.lines.push_back(line);
      for (std::size_t c = 0; c < coil_sens.size(); ++c)
        for (int n = 0; n < ks.nro; ++n) {
          std::complex<double> s = 0;
          for (std::size_t q = 0; q < points.size(); ++q)
            s += points[q].amplitude * fx[q][std::size_t(n)] * fy[q][std::size_t(j)] *
                 fz[q][std::size_t(p)];
          ks.data.push_back(std::complex<float>(coil_sens[c] * s));
        }
    }
  return ks;
}

inline ISMRMRD::Limit limit(int n) {
  ISMRMRD::Limit l;
  l.minimum = 0, l.maximum = unsigned(n - 1), l.center = unsigned(n / 2);
  return l;
}

inline std::string conventions_header_xml(const recon::KSpace& ks) {
  ISMRMRD::IsmrmrdHeader h;
  ISMRMRD::Encoding e;
  e.encodedSpace.matrixSize = {std::uint16_t(ks.nro), std::uint16_t(ks.ny), std::uint16_t(ks.nz)};
  e.encodedSpace.fieldOfView_mm = {float(2 * ks.fov_mm.x()), float(ks.fov_mm.y()),
                                   float(ks.fov_mm.z())};
  e.reconSpace.matrixSize = {std::uint16_t(ks.nx), std::uint16_t(ks.ny), std::uint16_t(ks.nz)};
  e.reconSpace.fieldOfView_mm = {float(ks.fov_mm.x()), float(ks.fov_mm.y()), float(ks.fov_mm.z())};
  e.encodingLimits.kspace_encoding_step_1 = limit(ks.ny);
  e.encodingLimits.kspace_encoding_step_2 = limit(ks.nz);
  e.trajectory = ISMRMRD::TrajectoryType::CARTESIAN;
  h.encoding.push_back(e);
  ISMRMRD::SequenceParameters sp;
  sp.TR = std::vector<float>{float(ks.tr_ms)};
  sp.TE = std::vector<float>{float(ks.te_ms)};
  sp.flipAngle_deg = std::vector<float>{float(ks.flip_angle_deg)};
  h.sequenceParameters = sp;
  ISMRMRD::AcquisitionSystemInformation sys;
  sys.receiverChannels = static_cast<unsigned short>(ks.ncoils);
  h.acquisitionSystemInformation = sys;
  h.experimentalConditions.H1resonanceFrequency_Hz = 127740000;
  std::ostringstream xml;
  ISMRMRD::serialize(h, xml);
  return xml.str();
}

inline void copy_lps(float (&dst)[3], const Eigen::Vector3d& v_s) {
  const Eigen::Vector3d v = recon::lps_from_scanner(v_s);
  for (int a = 0; a < 3; ++a) dst[a] = float(v[a]);
}

// Writes ks to path in the CONVENTIONS layout with the ISMRMRD library.
inline void write_conventions_ismrmrd(const recon::KSpace& ks, const std::string& path) {
  ISMRMRD::Dataset d(path.c_str(), "/dataset", true);
  d.writeHeader(conventions_header_xml(ks));
  ISMRMRD::Acquisition acq(std::uint16_t(ks.nro), std::uint16_t(ks.ncoils));
  for (std::size_t l = 0; l < ks.lines.size(); ++l) {
    const recon::KSpaceLine& line = ks.lines[l];
    acq.clearAllFlags();
    acq.scan_counter() = line.scan_counter;
    acq.acquisition_time_stamp() = line.time_stamp_ticks;
    acq.user_float()[0] = float(line.echo_time_s);
    acq.idx().kspace_encode_step_1 = std::uint16_t(line.step1);
    acq.idx().kspace_encode_step_2 = std::uint16_t(line.step2);
    acq.center_sample() = std::uint16_t(ks.nx);
    acq.sample_time_us() = float(ks.dwell_us);
    copy_lps(acq.read_dir(), line.read_dir_s);
    copy_lps(acq.phase_dir(), line.phase_dir_s);
    copy_lps(acq.slice_dir(), line.slice_dir_s);
    copy_lps(acq.position(), line.position_mm_s);
    if (l + 1 == ks.lines.size()) acq.setFlag(ISMRMRD::ISMRMRD_ACQ_LAST_IN_MEASUREMENT);
    std::copy(ks.line_data(l, 0), ks.line_data(l, 0) + std::size_t(ks.nro) * std::size_t(ks.ncoils),
              acq.getDataPtr());
    d.appendAcquisition(acq);
  }
}

}  // namespace pmc::test
