#include "pmc/tracker/allow_list.hpp"

#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange without it

#include <boost/asio/ip/address.hpp>
#include <cstdlib>

#include "pmc/core/error.hpp"

namespace pmc::tracker {
namespace {

namespace ip = boost::asio::ip;

// An address as (is IPv4, bytes); IPv4-mapped IPv6 becomes IPv4. False when `text` is not numeric.
bool to_bytes(const std::string& text, bool* v4, std::array<uint8_t, 16>* bytes) {
  boost::system::error_code ec;
  ip::address a = ip::make_address(text, ec);
  if (ec) return false;
  if (a.is_v6() && a.to_v6().is_v4_mapped()) a = ip::make_address_v4(ip::v4_mapped, a.to_v6());
  bytes->fill(0);
  *v4 = a.is_v4();
  if (*v4) {
    const auto b = a.to_v4().to_bytes();
    std::copy(b.begin(), b.end(), bytes->begin());
  } else {
    *bytes = a.to_v6().to_bytes();
  }
  return true;
}

}  // namespace

AllowList::AllowList(const std::vector<std::string>& entries, const std::string& what) {
  for (const std::string& e : entries) {
    const auto fail = [&]() {
      return bad_input(what + ": '" + e +
                       "' is not an address or ADDR/BITS prefix (e.g. 10.1.2.0/24, ::1)");
    };
    const auto slash = e.find('/');
    Prefix p;
    if (!to_bytes(e.substr(0, slash), &p.v4, &p.bytes)) throw fail();
    const int max_bits = p.v4 ? 32 : 128;
    p.bits = max_bits;
    if (slash != std::string::npos) {
      const std::string b = e.substr(slash + 1);
      if (b.empty() || b.size() > 3 || b.find_first_not_of("0123456789") != std::string::npos)
        throw fail();
      p.bits = std::atoi(b.c_str());
      if (p.bits > max_bits) throw fail();
    }
    prefixes_.push_back(p);
  }
}

bool AllowList::allows(const std::string& address) const {
  bool v4 = true;
  std::array<uint8_t, 16> bytes{};
  if (!to_bytes(address, &v4, &bytes)) return false;
  for (const Prefix& p : prefixes_) {
    if (p.v4 != v4) continue;
    bool match = true;
    for (int bit = 0; bit < p.bits && match; ++bit) {
      const uint8_t mask = static_cast<uint8_t>(0x80u >> (bit % 8));
      match = (bytes[static_cast<std::size_t>(bit / 8)] & mask) ==
              (p.bytes[static_cast<std::size_t>(bit / 8)] & mask);
    }
    if (match) return true;
  }
  return false;
}

std::vector<std::string> split_allow_list(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const auto comma = text.find(',', start);
    out.push_back(
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) return out;
    start = comma + 1;
  }
}

}  // namespace pmc::tracker
