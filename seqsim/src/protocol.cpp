#include "pmc/seqsim/protocol.hpp"

#include <cmath>
#include <sstream>

#include "pmc/core/error.hpp"
#include "pmc/core/limits.hpp"

namespace pmc::seqsim {
namespace {

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void require(bool ok, const std::string& where, const std::string& key, double value,
             const std::string& rule) {
  if (!ok) throw bad_input("protocol " + where + ": " + key + "=" + num(value) + " " + rule);
}

Protocol make(std::string name, std::array<int, 3> m, const Eigen::Vector3d& vox, double tr,
              double te, double flip) {
  Protocol p;
  p.name = std::move(name);
  p.matrix = m;
  p.voxel_mm = vox;
  p.tr_ms = tr;
  p.te_ms = te;
  p.flip_deg = flip;
  p.bandwidth_hz_per_pixel = 400;
  p.slab_mm = p.fov_mm().z();
  return p;
}

}  // namespace

void Protocol::line_indices(int tr, int& phase, int& partition) const {
  if (line_order == LineOrder::kPhaseOuter) {
    phase = tr / matrix[2];
    partition = tr % matrix[2];
  } else {
    partition = tr / matrix[1];
    phase = tr % matrix[1];
  }
}

int Protocol::tr_of(int phase, int partition) const {
  return line_order == LineOrder::kPhaseOuter ? phase * matrix[2] + partition
                                              : partition * matrix[1] + phase;
}

Eigen::Vector3d Protocol::k_logical(int phase, int partition, double n) const {
  const Eigen::Vector3d fov = fov_mm();
  const int phase_centre = matrix[1] / 2, partition_centre = matrix[2] / 2;
  return {(n - centre_sample()) / (readout_oversampling * fov.x()),
          (phase - phase_centre) / fov.y(), (partition - partition_centre) / fov.z()};
}

void Protocol::validate(const std::string& where) const {
  const char* axes[3] = {"matrix[0] (read)", "matrix[1] (phase)", "matrix[2] (partition)"};
  for (int a = 0; a < 3; ++a) {
    require(matrix[size_t(a)] > 0 && matrix[size_t(a)] <= core::kMaxMatrix, where, axes[a],
            matrix[size_t(a)], "must be in " + core::range_text(core::kMaxMatrix));
    require(std::isfinite(voxel_mm[a]) && voxel_mm[a] > 0, where,
            "voxel_mm[" + std::to_string(a) + "]", voxel_mm[a], "must be a finite number > 0");
  }
  require(matrix[0] % 2 == 0, where, "matrix[0] (read)", matrix[0], "must be even");
  require(readout_oversampling >= 1 && readout_oversampling <= 4, where, "readout_oversampling",
          readout_oversampling, "must be in 1..4");
  require(std::isfinite(tr_ms) && tr_ms > 0, where, "tr_ms", tr_ms, "must be a finite number > 0");
  require(std::isfinite(te_ms) && te_ms > 0, where, "te_ms", te_ms, "must be a finite number > 0");
  require(std::isfinite(flip_deg) && flip_deg > 0 && flip_deg < 180, where, "flip_deg", flip_deg,
          "must be in (0, 180)");
  require(std::isfinite(bandwidth_hz_per_pixel) && bandwidth_hz_per_pixel > 0, where,
          "bandwidth_hz_per_pixel", bandwidth_hz_per_pixel, "must be a finite number > 0");
  require(std::isfinite(slab_mm) && slab_mm > 0, where, "slab_mm", slab_mm,
          "must be a finite number > 0");
  require(std::isfinite(slab_edge_mm) && slab_edge_mm >= 0 && slab_edge_mm < slab_mm, where,
          "slab_edge_mm", slab_edge_mm,
          "must be a finite number >= 0 and < slab_mm=" + num(slab_mm));
  require(dummy_trs >= 0 && dummy_trs <= kMaxDummyTrs, where, "dummy_trs", dummy_trs,
          "must be an integer in 0.." + std::to_string(kMaxDummyTrs));
  const double half_ro_ms = 0.5e3 * readout_s();
  require(te_ms - half_ro_ms >= 1.0, where, "te_ms", te_ms,
          "must leave >= 1 ms before the readout (te_ms - readout/2 = " + num(te_ms - half_ro_ms) +
              " ms, readout " + num(2 * half_ro_ms) + " ms)");
  require(te_ms + half_ro_ms <= tr_ms - 0.5, where, "te_ms", te_ms,
          "must end the readout >= 0.5 ms before TR (te_ms + readout/2 = " +
              num(te_ms + half_ro_ms) + " ms > tr_ms - 0.5 = " + num(tr_ms - 0.5) + " ms)");
}

Protocol preset_protocol(const std::string& name) {
  Protocol p;
  if (name == "fig9")
    p = make("fig9", {256, 228, 32}, {0.7, 0.7, 4.0}, 7.5, 3.76, 8);
  else if (name == "fig8")
    p = make("fig8", {256, 228, 64}, {0.7, 0.7, 2.0}, 10, 8, 10);
  else if (name == "quick")
    p = make("quick", {80, 64, 16}, {2.0, 2.5, 8.0}, 7.5, 3.76, 8);
  else
    throw bad_input("protocol: unknown preset '" + name +
                    "' (expected fig9, fig8, quick or a FILE.toml)");
  p.validate("preset " + name);
  return p;
}

std::vector<std::string> preset_names() { return {"fig9", "fig8", "quick"}; }

Protocol resolve_protocol(const std::string& preset_or_file) {
  const bool is_file =
      preset_or_file.size() > 5 && preset_or_file.substr(preset_or_file.size() - 5) == ".toml";
  return is_file ? load_protocol_toml(preset_or_file) : preset_protocol(preset_or_file);
}

std::string to_string(LineOrder order) {
  return order == LineOrder::kPhaseOuter ? "phase_outer" : "partition_outer";
}

std::string to_string(SpinStart start) { return start == SpinStart::steady ? "steady" : "relaxed"; }

}  // namespace pmc::seqsim
