// libFuzzer target: pmc::recon::read_ismrmrd_image on a valid in-memory HDF5 file whose XML header
// and acquisitions are the fuzzer's bytes. HDF5's own file-format parser is not what is fuzzed
// here (it is third-party; raw files found to crash it are replayed by the e2e suite,
// fuzz/known-crashes/raw_h5/): every input becomes a well-formed file (detail::ImageWriter, HDF5's
// core driver, nothing on disk), so the fuzzer reaches our header checks, acquisition checks and
// k-space validation thousands of times a second. Anything but a pmc::Error of bad input escaping
// the reader, and any k-space the reader returns that validate_kspace rejects, is a finding.
//
// Input layout (little-endian; fuzz/make_ismrmrd_seeds.py writes seeds in it):
//   u16 L, then L bytes of XML header text;
//   then up to kMaxAcqs records, each: sizeof(AcqHead) = 112 bytes copied into the head (ISMRMRD's
//   member names and order, see recon/src/ismrmrd_bulk.hpp), u16 S, then S complex-float samples
//   (8 bytes each). A short tail is zero-filled.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "ismrmrd_bulk.hpp"
#include "pmc/core/error.hpp"
#include "pmc/recon/kspace.hpp"

namespace {

using pmc::recon::detail::AcqHead;
using pmc::recon::detail::AcqRecord;
static_assert(sizeof(AcqHead) == 112, "fuzz/make_ismrmrd_seeds.py packs 112-byte heads");

constexpr std::size_t kMaxAcqs = 64;

struct Reader {
  const uint8_t* p;
  std::size_t left;
  std::size_t take(void* out, std::size_t n) {
    const std::size_t k = n < left ? n : left;
    if (k) std::memcpy(out, p, k);
    if (k < n) std::memset(static_cast<char*>(out) + k, 0, n - k);
    p += k;
    left -= k;
    return k;
  }
  uint16_t u16() {
    uint8_t b[2];
    take(b, 2);
    return uint16_t(b[0] | (b[1] << 8));
  }
};

// The reader's outcome as text: "ok LINES" or the bad-input message without the file name. Aborts
// on any other outcome (a finding).
template <class Read>
std::string outcome(Read&& read_kspace) {
  try {
    const pmc::recon::KSpace ks = read_kspace();
    try {
      pmc::recon::validate_kspace(ks, "fuzz");
    } catch (const pmc::Error&) {
      std::abort();  // the reader returned k-space it should have rejected
    }
    return "ok " + std::to_string(ks.lines.size());
  } catch (const pmc::Error& e) {
    if (e.kind() != pmc::ErrorKind::kBadInput || std::string(e.what()).empty()) {
      std::fprintf(stderr, "fuzz: %s\n", e.what());
      std::abort();  // bad bytes are bad input, said in words
    }
    return e.what();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: non-pmc exception escaped the reader: %s\n", e.what());
    std::abort();
  }
}

std::string read(const pmc::recon::detail::H5File& file) {
  return outcome([&] { return pmc::recon::detail::read_open_file(file, "fuzz input"); });
}

std::string read_image(const std::vector<unsigned char>& image) {
  return outcome(
      [&] { return pmc::recon::read_ismrmrd_image(image.data(), image.size(), "fuzz input"); });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Reader in{data, size};
  std::string xml(in.u16(), '\0');
  xml.resize(in.take(xml.data(), xml.size()));
  xml.resize(std::strlen(xml.c_str()));  // HDF5 stores C strings
  std::vector<AcqRecord> acqs;
  while (in.left > 0 && acqs.size() < kMaxAcqs) {
    AcqRecord r;
    in.take(&r.head, sizeof r.head);
    const std::size_t n = in.u16();
    r.samples.resize(n);
    in.take(r.samples.data(), n * sizeof(r.samples[0]));
    acqs.push_back(std::move(r));
  }
  // One in-memory file for many inputs, rewritten per input (opening a file costs HDF5 a
  // half-megabyte cache table, which dominated the run), and made anew every 256 inputs (the
  // rewritten variable-length data leaves garbage in the file's heap). Every 64th input is also
  // read through the file-image entry point, which must give the same answer.
  static std::unique_ptr<pmc::recon::detail::ImageWriter> writer;
  static unsigned runs = 0;
  try {
    if (runs % 256 == 0) {
      writer.reset();  // the old file closes first: both would have the same name
      writer = std::make_unique<pmc::recon::detail::ImageWriter>();
    }
    writer->set(xml, acqs);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: the harness could not write the input: %s\n", e.what());
    std::abort();
  }
  const std::string direct = read(writer->file());
  if (runs++ % 64 == 0) {
    const std::vector<unsigned char> image = writer->image();
    const std::string via_image = read_image(image);
    if (via_image != direct) {
      std::fprintf(stderr, "fuzz: the open file and its image disagree:\n%s\n%s\n", direct.c_str(),
                   via_image.c_str());
      std::abort();
    }
  }
  return 0;
}
