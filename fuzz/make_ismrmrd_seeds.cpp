// Seed writer for fuzz_ismrmrd (not a fuzzer; run by hand, its output is committed): converts
// ISMRMRD files into fuzz_ismrmrd's input layout (fuzz_ismrmrd.cpp) — the XML header, then every
// acquisition's 112-byte head and samples.
//   build/fuzz/fuzz/fuzz_make_ismrmrd_seeds OUT_DIR FILE.h5...
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "ismrmrd_bulk.hpp"

namespace {

void put16(std::vector<unsigned char>& out, std::size_t v) {
  out.push_back(static_cast<unsigned char>(v & 0xff));
  out.push_back(static_cast<unsigned char>((v >> 8) & 0xff));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: fuzz_make_ismrmrd_seeds OUT_DIR FILE.h5...\n");
    return 2;
  }
  namespace d = pmc::recon::detail;
  for (int i = 2; i < argc; ++i) {
    try {
      const d::H5File file = d::H5File::open(argv[i]);
      const std::string xml = d::read_header_xml(file, "/dataset");
      if (xml.size() > 0xffff) throw std::runtime_error("header longer than 65535 bytes");
      std::vector<unsigned char> out;
      put16(out, xml.size());
      out.insert(out.end(), xml.begin(), xml.end());
      d::for_each_acquisition(
          file, "/dataset",
          [&](std::uint32_t, const d::AcqHead& head, const std::complex<float>* s, std::size_t n) {
            const auto* h = reinterpret_cast<const unsigned char*>(&head);
            out.insert(out.end(), h, h + sizeof head);
            put16(out, n);
            const auto* b = reinterpret_cast<const unsigned char*>(s);
            out.insert(out.end(), b, b + n * sizeof(*s));
          });
      std::string name = argv[i];
      name = name.substr(name.find_last_of('/') + 1);
      name = std::string(argv[1]) + "/" + name.substr(0, name.rfind('.')) + ".seed";
      std::FILE* f = std::fopen(name.c_str(), "wb");
      if (!f || std::fwrite(out.data(), 1, out.size(), f) != out.size() || std::fclose(f) != 0) {
        std::fprintf(stderr, "fuzz_make_ismrmrd_seeds: cannot write %s\n", name.c_str());
        return 1;
      }
      std::printf("%s: %zu bytes\n", name.c_str(), out.size());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fuzz_make_ismrmrd_seeds: %s: %s\n", argv[i], e.what());
      return 1;
    }
  }
  return 0;
}
