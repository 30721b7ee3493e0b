#pragma once
// Which peers may query the tracker: numeric addresses or CIDR prefixes ("10.1.2.0/24",
// "fe80::/10", "192.168.0.7"). The default is loopback only, so a tracker listening on a
// non-loopback address still serves nobody remote until the scanner's address is listed.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace pmc::tracker {

inline const std::vector<std::string> kLoopbackOnly{"127.0.0.0/8", "::1/128"};

class AllowList {
 public:
  // Parses every entry; throws pmc::Error (bad input) naming `what` and the bad entry.
  AllowList(const std::vector<std::string>& entries, const std::string& what);
  // `address` is numeric IPv4/IPv6 text; an IPv4-mapped IPv6 peer (::ffff:a.b.c.d) is matched
  // as the IPv4 address. Anything that does not parse is not allowed.
  bool allows(const std::string& address) const;

 private:
  struct Prefix {
    bool v4 = true;
    std::array<uint8_t, 16> bytes{};
    int bits = 0;
  };
  std::vector<Prefix> prefixes_;
};

// "a,b,c" -> {"a","b","c"} (the CLI's --allow); empty items are kept so they fail parsing.
std::vector<std::string> split_allow_list(const std::string& text);

}  // namespace pmc::tracker
