#include <gtest/gtest.h>

#include <fstream>

#include "pmc/core/error.hpp"
#include "pmc/seqsim/protocol.hpp"
#include "test_util.hpp"

using namespace pmc::seqsim;

namespace {

std::string write_toml(const std::string& name, const std::string& text) {
  const std::string path = seqsim_test::scratch(name);
  std::ofstream(path) << text;
  return path;
}

std::string error_of(const std::string& toml_text) {
  try {
    load_protocol_toml(write_toml("bad.toml", toml_text));
  } catch (const pmc::Error& e) {
    EXPECT_EQ(e.kind(), pmc::ErrorKind::kBadInput);
    const std::string m = e.what();
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    return m;
  }
  ADD_FAILURE() << "no error for: " << toml_text;
  return "";
}

}  // namespace

TEST(Protocol, PresetsMatchThePaperProtocols) {
  const Protocol f9 = preset_protocol("fig9");
  EXPECT_EQ(f9.n_lines(), 7296);
  EXPECT_EQ(f9.n_readout(), 512);
  EXPECT_NEAR(f9.scan_duration_s(), 54.72, 1e-9);
  EXPECT_NEAR(f9.fov_mm().x(), 179.2, 1e-9);
  EXPECT_NEAR(f9.fov_mm().y(), 159.6, 1e-9);
  EXPECT_NEAR(f9.fov_mm().z(), 128, 1e-9);
  EXPECT_DOUBLE_EQ(f9.te_ms, 3.76);
  const Protocol f8 = preset_protocol("fig8");
  EXPECT_EQ(f8.n_lines(), 14592);
  EXPECT_NEAR(f8.scan_duration_s(), 145.92, 1e-9);
  EXPECT_DOUBLE_EQ(f8.flip_deg, 10);
  const Protocol q = preset_protocol("quick");
  EXPECT_EQ(q.n_lines(), 1024);
  EXPECT_NEAR(q.fov_mm().x(), 160, 1e-9);
  EXPECT_NEAR(q.readout_s(), 2.5e-3, 1e-12);
  EXPECT_NEAR(q.dwell_s(), 2.5e-3 / 160, 1e-15);
}

TEST(Protocol, TomlFilesInTheRepoEqualThePresets) {
  for (const std::string name : {"fig9", "fig8", "quick"}) {
    const Protocol a =
        load_protocol_toml(std::string(PMC_SOURCE_DIR) + "/protocols/" + name + ".toml");
    const Protocol b = preset_protocol(name);
    EXPECT_EQ(a.matrix, b.matrix) << name;
    EXPECT_TRUE(a.voxel_mm.isApprox(b.voxel_mm)) << name;
    EXPECT_DOUBLE_EQ(a.tr_ms, b.tr_ms);
    EXPECT_DOUBLE_EQ(a.te_ms, b.te_ms);
    EXPECT_DOUBLE_EQ(a.flip_deg, b.flip_deg);
    EXPECT_DOUBLE_EQ(a.slab_mm, b.slab_mm);
  }
  const Protocol po =
      load_protocol_toml(std::string(PMC_SOURCE_DIR) + "/protocols/quick-partition-outer.toml");
  EXPECT_EQ(po.line_order, LineOrder::kPartitionOuter);
  int j, p;
  po.line_indices(17, j, p);
  EXPECT_EQ(j, 17 % 64);
  EXPECT_EQ(p, 0);
}

TEST(Protocol, LineOrderPhaseOuter) {
  const Protocol q = preset_protocol("quick");
  int j, p;
  q.line_indices(16 * 5 + 3, j, p);
  EXPECT_EQ(j, 5);
  EXPECT_EQ(p, 3);
  EXPECT_EQ(q.tr_of(5, 3), 83);
  const Eigen::Vector3d k = q.k_logical(32, 8, 80);
  EXPECT_NEAR(k.norm(), 0, 1e-15);
  EXPECT_NEAR(q.k_logical(0, 8, 0).x(), -80 / 320.0, 1e-15);
}

TEST(Protocol, BadInputsGiveOneLineNamingFileKeyValue) {
  EXPECT_NE(error_of("matrix = [0, 64, 16]").find("matrix[0] (read)=0"), std::string::npos);
  EXPECT_NE(error_of("voxel_mm = [2, -1, 8]").find("voxel_mm[1]=-1"), std::string::npos);
  EXPECT_NE(error_of("tr_ms = nan").find("tr_ms"), std::string::npos);
  EXPECT_NE(error_of("te_ms = 2.0").find("te_ms=2"), std::string::npos);    // TE − 1.25 < 1 ms
  EXPECT_NE(error_of("te_ms = 6.5").find("before TR"), std::string::npos);  // TE + 1.25 > TR − 0.5
  EXPECT_NE(error_of("preset = \"fig10\"").find("preset=\"fig10\""), std::string::npos);
  EXPECT_NE(error_of("flip = 8").find("flip="), std::string::npos);  // unknown key
  EXPECT_NE(error_of("tr_ms = \"long\"").find("must be a number"), std::string::npos);
  EXPECT_NE(error_of("matrix = [80, 64]").find("array of 3"), std::string::npos);
  EXPECT_NE(error_of("line_order = \"random\"").find("line_order"), std::string::npos);
  EXPECT_NE(error_of("tr_ms = = 3").find("malformed TOML"), std::string::npos);
  EXPECT_NE(error_of("te_ms = 2.0").find("bad.toml"), std::string::npos);
  EXPECT_THROW(preset_protocol("fig10"), pmc::Error);
  EXPECT_THROW(load_protocol_toml("/nonexistent/x.toml"), pmc::Error);
}
