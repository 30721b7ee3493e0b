// ISMRMRD reader for the CONVENTIONS layout. Third-party failures (HDF5, ISMRMRD, XML) are
// translated here into one-line pmc::Error messages naming the file.
#include <ismrmrd/ismrmrd.h>
#include <ismrmrd/xml.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <mutex>

#include "ismrmrd_bulk.hpp"
#include "pmc/core/error.hpp"
#include "pmc/recon/image.hpp"
#include "pmc/recon/kspace.hpp"

namespace pmc::recon {
namespace {

constexpr int kMaxDim = 65535;

// ISMRMRD stacks HDF5's messages "... (file:line: what ... (file:line: what)"; the innermost
// one says what is wrong with the file ("file signature not found", "truncated file").
std::string innermost(std::string msg) {
  for (char& c : msg)
    if (c == '\n' || c == '\r') c = ' ';
  const auto colon = msg.rfind(": ");
  if (colon == std::string::npos) return msg;
  std::string tail = msg.substr(colon + 2);
  while (!tail.empty() && (tail.back() == ')' || tail.back() == ' ')) tail.pop_back();
  return tail.empty() ? msg : tail;
}

struct HeaderInfo {
  KSpace ks;
  int max_step1 = 0, max_step2 = 0;  // inclusive limits the counters must respect
};

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw bad_input("read_ismrmrd " + path + ": " + what);
}

void check_dim(const std::string& path, const std::string& field, long v) {
  if (v <= 0 || v > kMaxDim)
    fail(path, field + "=" + std::to_string(v) + " must be in 1.." + std::to_string(kMaxDim));
}

double first_or_zero(const ISMRMRD::Optional<std::vector<float>>& v) {
  return (v && !v->empty()) ? double(v->front()) : 0.0;
}

HeaderInfo parse_header(const std::string& xml, const std::string& path) {
  ISMRMRD::IsmrmrdHeader h;
  try {
    ISMRMRD::deserialize(xml.c_str(), h);
  } catch (const std::exception& e) {
    fail(path, std::string("header XML does not parse: ") + e.what());
  }
  if (h.encoding.empty()) fail(path, "header has no <encoding>");
  const ISMRMRD::Encoding& enc = h.encoding.front();
  HeaderInfo info;
  KSpace& ks = info.ks;
  ks.nro = int(enc.encodedSpace.matrixSize.x);
  ks.ny = int(enc.encodedSpace.matrixSize.y);
  ks.nz = int(enc.encodedSpace.matrixSize.z);
  ks.nx = int(enc.reconSpace.matrixSize.x);
  check_dim(path, "encodedSpace.matrixSize.x", ks.nro);
  check_dim(path, "encodedSpace.matrixSize.y", ks.ny);
  check_dim(path, "encodedSpace.matrixSize.z", ks.nz);
  check_dim(path, "reconSpace.matrixSize.x", ks.nx);
  if (ks.nx > ks.nro)
    fail(path, "reconSpace.matrixSize.x=" + std::to_string(ks.nx) +
                   " exceeds encodedSpace.matrixSize.x=" + std::to_string(ks.nro));
  const auto& fov = enc.reconSpace.fieldOfView_mm;
  ks.fov_mm = {fov.x, fov.y, fov.z};
  if (!(ks.fov_mm.minCoeff() > 0) || !ks.fov_mm.allFinite())
    fail(path, "reconSpace.fieldOfView_mm must be finite and > 0");
  info.max_step1 = ks.ny - 1;
  info.max_step2 = ks.nz - 1;
  const auto& lim = enc.encodingLimits;
  if (lim.kspace_encoding_step_1)
    info.max_step1 = std::min<int>(info.max_step1, int(lim.kspace_encoding_step_1->maximum));
  if (lim.kspace_encoding_step_2)
    info.max_step2 = std::min<int>(info.max_step2, int(lim.kspace_encoding_step_2->maximum));
  if (h.sequenceParameters) {
    ks.tr_ms = first_or_zero(h.sequenceParameters->TR);
    ks.te_ms = first_or_zero(h.sequenceParameters->TE);
    ks.flip_angle_deg = first_or_zero(h.sequenceParameters->flipAngle_deg);
  }
  if (h.acquisitionSystemInformation && h.acquisitionSystemInformation->receiverChannels)
    ks.ncoils = int(*h.acquisitionSystemInformation->receiverChannels);
  return info;
}

Eigen::Vector3d scanner_vec(const float (&v)[3]) { return scanner_from_lps({v[0], v[1], v[2]}); }

// Validates one acquisition against the header and appends it to ks.
void add_line(KSpace& ks, const HeaderInfo& info, uint32_t index, uint32_t nacq,
              const detail::AcqHead& head, const std::complex<float>* samples, std::size_t count,
              const std::string& path) {
  const std::string where = "acquisition " + std::to_string(index) + ": ";
  if (ks.ncoils == 0) ks.ncoils = head.active_channels;
  if (head.number_of_samples != ks.nro)
    fail(path, where + "number_of_samples=" + std::to_string(head.number_of_samples) +
                   " but encodedSpace.matrixSize.x=" + std::to_string(ks.nro));
  if (head.active_channels != ks.ncoils || ks.ncoils <= 0)
    fail(path, where + "active_channels=" + std::to_string(head.active_channels) +
                   " but receiverChannels=" + std::to_string(ks.ncoils));
  const std::size_t n = std::size_t(ks.nro) * std::size_t(ks.ncoils);
  if (count != n)
    fail(path, where + "holds " + std::to_string(count) +
                   " samples, expected number_of_samples*active_channels=" + std::to_string(n));
  KSpaceLine line;
  line.step1 = head.kspace_encode_step_1;
  line.step2 = head.kspace_encode_step_2;
  if (line.step1 > info.max_step1)
    fail(path, where + "idx.kspace_encode_step_1=" + std::to_string(line.step1) +
                   " exceeds the limit " + std::to_string(info.max_step1) +
                   " (encodingLimits / encodedSpace.matrixSize.y)");
  if (line.step2 > info.max_step2)
    fail(path, where + "idx.kspace_encode_step_2=" + std::to_string(line.step2) +
                   " exceeds the limit " + std::to_string(info.max_step2) +
                   " (encodingLimits / encodedSpace.matrixSize.z)");
  line.scan_counter = head.scan_counter;
  line.time_stamp_ticks = head.acquisition_time_stamp;
  line.echo_time_s = double(head.user_float[0]);
  line.flags = head.flags;
  line.read_dir_s = scanner_vec(head.read_dir);
  line.phase_dir_s = scanner_vec(head.phase_dir);
  line.slice_dir_s = scanner_vec(head.slice_dir);
  line.position_mm_s = scanner_vec(head.position);
  const float* p = reinterpret_cast<const float*>(samples);
  bool finite = true;
  for (std::size_t i = 0; i < 2 * n; ++i)
    finite &= std::abs(p[i]) <= std::numeric_limits<float>::max();
  if (!finite) fail(path, where + "data holds a non-finite sample");
  if (ks.lines.empty()) {
    ks.dwell_us = double(head.sample_time_us);
    // Reserve once (growth by copying 240 MB dominated the read); bounded by the encoding size.
    const std::size_t lines =
        std::min<std::size_t>(nacq, 4 * std::size_t(ks.ny) * std::size_t(ks.nz));
    ks.lines.reserve(lines);
    ks.data.reserve(lines * n);
  }
  ks.lines.push_back(line);
  ks.data.insert(ks.data.end(), samples, samples + n);
}

// Reads the file's header and acquisitions through our own checked HDF5 code (ismrmrd_bulk.hpp);
// `path` names the file in messages.
KSpace read_file(const detail::H5File& file, const std::string& path) {
  const uint32_t nacq = uint32_t(detail::count_acquisitions(file, "/dataset"));
  HeaderInfo info = parse_header(detail::read_header_xml(file, "/dataset"), path);
  if (nacq == 0) fail(path, "the dataset holds no acquisitions");
  KSpace& ks = info.ks;
  detail::for_each_acquisition(
      file, "/dataset",
      [&](uint32_t a, const detail::AcqHead& head, const std::complex<float>* samples,
          std::size_t count) {
        if (ISMRMRD::ismrmrd_is_flag_set(head.flags, ISMRMRD::ISMRMRD_ACQ_IS_NOISE_MEASUREMENT))
          return;
        add_line(ks, info, a, nacq, head, samples, count, path);
      });
  if (ks.lines.empty()) fail(path, "the dataset holds only noise acquisitions");
  return std::move(ks);
}

// Runs read(), translating third-party failures into one bad_input line naming `path`.
template <class Read>
KSpace read_checked(const std::string& path, Read&& read) {
  try {
    KSpace ks = read();
    validate_kspace(ks, "read_ismrmrd " + path);
    return ks;
  } catch (const pmc::Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    throw bad_input("read_ismrmrd " + path + ": not a readable ISMRMRD file (" +
                    innermost(e.what()) + ")");
  }
}

}  // namespace

KSpace read_ismrmrd(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw bad_input("read_ismrmrd: no such file " + path);
  return read_checked(path, [&] { return read_file(detail::H5File::open(path), path); });
}

KSpace detail::read_open_file(const detail::H5File& file, const std::string& name) {
  return read_checked(name, [&] { return read_file(file, name); });
}

KSpace read_ismrmrd_image(const void* data, std::size_t size, const std::string& name) {
  return read_checked(name,
                      [&] { return read_file(detail::H5File::open_image(data, size), name); });
}

void validate_kspace(const KSpace& ks, const std::string& what) {
  auto bad = [&](const std::string& m) { return bad_input(what + ": " + m); };
  if (ks.nro <= 0 || ks.nx <= 0 || ks.ny <= 0 || ks.nz <= 0 || ks.ncoils <= 0)
    throw bad(" sizes nro/nx/ny/nz/ncoils must all be > 0");
  if (ks.nx > ks.nro)
    throw bad("nx=" + std::to_string(ks.nx) + " exceeds nro=" + std::to_string(ks.nro));
  if (!(ks.fov_mm.minCoeff() > 0)) throw bad("fov_mm must be > 0");
  if (ks.data.size() != ks.lines.size() * std::size_t(ks.ncoils) * std::size_t(ks.nro))
    throw bad("data holds " + std::to_string(ks.data.size()) +
              " samples, expected lines*ncoils*nro");
  for (std::size_t l = 0; l < ks.lines.size(); ++l) {
    const KSpaceLine& line = ks.lines[l];
    if (line.step1 < 0 || line.step1 >= ks.ny || line.step2 < 0 || line.step2 >= ks.nz)
      throw bad("line " + std::to_string(l) + ": counters (" + std::to_string(line.step1) + "," +
                std::to_string(line.step2) + ") outside the " + std::to_string(ks.ny) + "x" +
                std::to_string(ks.nz) + " encoding");
  }
}

}  // namespace pmc::recon
