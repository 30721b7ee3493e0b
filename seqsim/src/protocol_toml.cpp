// Protocol files: every key is checked for type and range; unknown keys are errors, so a typo never
// silently leaves a default in place.
#include <toml++/toml.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "pmc/core/error.hpp"
#include "pmc/seqsim/protocol.hpp"

namespace pmc::seqsim {
namespace {

std::string show(const toml::node& n) {
  std::ostringstream s;
  n.visit([&](const auto& x) { s << x; });
  return s.str();
}

[[noreturn]] void fail(const std::string& file, const std::string& key, const std::string& value,
                       const std::string& expected) {
  throw bad_input("protocol " + file + ": " + key + "=" + value + " " + expected);
}

double number(const std::string& file, const std::string& key, const toml::node& n) {
  if (auto v = n.value<double>(); v && (n.is_floating_point() || n.is_integer())) {
    if (!std::isfinite(*v)) fail(file, key, show(n), "must be a finite number");
    return *v;
  }
  fail(file, key, show(n), "must be a number");
}

int integer(const std::string& file, const std::string& key, const toml::node& n) {
  if (!n.is_integer()) fail(file, key, show(n), "must be an integer");
  const int64_t v = *n.value<int64_t>();
  if (v < -1000000 || v > 1000000) fail(file, key, show(n), "is out of range");
  return int(v);
}

template <typename T, typename F>
std::array<T, 3> triple(const std::string& file, const std::string& key, const toml::node& n,
                        F get) {
  const toml::array* a = n.as_array();
  if (!a || a->size() != 3) fail(file, key, show(n), "must be an array of 3 values");
  std::array<T, 3> out{};
  for (size_t i = 0; i < 3; ++i)
    out[i] = get(file, key + "[" + std::to_string(i) + "]", *a->get(i));
  return out;
}

void apply(Protocol& p, const std::string& file, const std::string& key, const toml::node& n) {
  if (key == "name") {
    if (!n.is_string()) fail(file, key, show(n), "must be a string");
    p.name = *n.value<std::string>();
  } else if (key == "matrix") {
    p.matrix = triple<int>(file, key, n, integer);
  } else if (key == "voxel_mm") {
    auto v = triple<double>(file, key, n, number);
    p.voxel_mm = {v[0], v[1], v[2]};
  } else if (key == "readout_oversampling") {
    p.readout_oversampling = integer(file, key, n);
  } else if (key == "tr_ms") {
    p.tr_ms = number(file, key, n);
  } else if (key == "te_ms") {
    p.te_ms = number(file, key, n);
  } else if (key == "flip_deg") {
    p.flip_deg = number(file, key, n);
  } else if (key == "bandwidth_hz_per_pixel") {
    p.bandwidth_hz_per_pixel = number(file, key, n);
  } else if (key == "slab_mm") {
    p.slab_mm = number(file, key, n);
  } else if (key == "line_order") {
    const auto s = n.value<std::string>();
    if (!n.is_string() || (*s != "phase_outer" && *s != "partition_outer"))
      fail(file, key, show(n), "must be \"phase_outer\" or \"partition_outer\"");
    p.line_order = *s == "phase_outer" ? LineOrder::kPhaseOuter : LineOrder::kPartitionOuter;
  } else if (key == "slab_edge_mm") {
    p.slab_edge_mm = number(file, key, n);
  } else if (key == "start") {
    const auto s = n.value<std::string>();
    if (!n.is_string() || (*s != "steady" && *s != "relaxed"))
      fail(file, key, show(n), "must be \"steady\" or \"relaxed\"");
    p.start = *s == "steady" ? SpinStart::steady : SpinStart::relaxed;
  } else if (key == "dummy_trs") {
    // The range is Protocol::validate's; a value beyond int gets the same message here.
    const std::string rule = "must be an integer in 0.." + std::to_string(kMaxDummyTrs);
    if (!n.is_integer()) fail(file, key, show(n), rule);
    const int64_t v = *n.value<int64_t>();
    if (v < 0 || v > kMaxDummyTrs) fail(file, key, show(n), rule);
    p.dummy_trs = int(v);
  } else {
    fail(file, key, show(n),
         "is not a protocol key (expected preset, name, matrix, voxel_mm, readout_oversampling, "
         "tr_ms, te_ms, flip_deg, bandwidth_hz_per_pixel, slab_mm, slab_edge_mm, line_order, "
         "start, dummy_trs)");
  }
}

}  // namespace

Protocol load_protocol_toml(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw bad_input("protocol " + path +
                    ": not a readable file (expected a preset name or a .toml file)");
  std::ifstream in(path);
  if (!in) throw bad_input("protocol " + path + ": cannot open the file");
  toml::table table;
  try {
    table = toml::parse(in, path);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw bad_input("protocol " + path + ":" + std::to_string(b.line) + ":" +
                    std::to_string(b.column) + ": malformed TOML: " + std::string(e.description()));
  }
  Protocol p = preset_protocol("quick");
  bool slab_given = false;
  if (const toml::node* base = table.get("preset")) {
    if (!base->is_string())
      fail(path, "preset", show(*base), "must be a string (fig9, fig8 or quick)");
    const std::string name = *base->value<std::string>();
    if (name != "fig9" && name != "fig8" && name != "quick")
      fail(path, "preset", "\"" + name + "\"", "is not a preset (expected fig9, fig8 or quick)");
    p = preset_protocol(name);
  }
  p.name = path;
  for (const auto& [k, v] : table) {
    const std::string key(k.str());
    if (key == "preset") continue;
    apply(p, path, key, v);
    slab_given = slab_given || key == "slab_mm";
  }
  if (!slab_given) p.slab_mm = p.fov_mm().z();
  p.validate(path);
  return p;
}

}  // namespace pmc::seqsim
