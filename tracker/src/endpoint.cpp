#include "pmc/tracker/endpoint.hpp"

#include <cstdlib>

#include "pmc/core/error.hpp"

namespace pmc::tracker {

Endpoint parse_endpoint(const std::string& text, const std::string& what) {
  const auto fail = [&]() {
    return bad_input(what + ": '" + text +
                     "' is not ADDR:PORT (e.g. 127.0.0.1:5555, port 0-65535)");
  };
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) throw fail();
  std::string host = text.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  const std::string port_text = text.substr(colon + 1);
  if (port_text.size() > 5 || port_text.find_first_not_of("0123456789") != std::string::npos)
    throw fail();
  const long port = std::strtol(port_text.c_str(), nullptr, 10);
  if (port > 65535 || host.empty()) throw fail();
  return Endpoint{host, static_cast<uint16_t>(port)};
}

std::string format_endpoint(const Endpoint& e) {
  const bool v6 = e.host.find(':') != std::string::npos;
  return (v6 ? "[" + e.host + "]" : e.host) + ":" + std::to_string(e.port);
}

}  // namespace pmc::tracker
