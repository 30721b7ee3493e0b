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

// The whole message for a bad file (its own scratch name: ctest runs the tests in parallel).
std::string message_of(const std::string& toml_text, std::string* path) {
  *path = write_toml("bad_spin.toml", toml_text);
  try {
    load_protocol_toml(*path);
  } catch (const pmc::Error& e) {
    EXPECT_EQ(e.kind(), pmc::ErrorKind::kBadInput);
    return e.what();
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

TEST(Protocol, SpinHistoryKeysDefaultAndAreAccepted) {
  for (const auto& name : preset_names()) {
    const Protocol p = preset_protocol(name);
    EXPECT_EQ(p.start, SpinStart::steady) << name;
    EXPECT_EQ(p.dummy_trs, 0) << name;
    EXPECT_EQ(p.slab_edge_mm, 0) << name;
  }
  const Protocol d = load_protocol_toml(write_toml("spin_default.toml", "preset = \"fig9\"\n"));
  EXPECT_EQ(d.start, SpinStart::steady);
  EXPECT_EQ(d.dummy_trs, 0);
  EXPECT_EQ(d.slab_edge_mm, 0);
  const Protocol p = load_protocol_toml(
      write_toml("spin_keys.toml",
                 "start = \"relaxed\"\ndummy_trs = 100000\nslab_mm = 80\nslab_edge_mm = 4.5\n"));
  EXPECT_EQ(p.start, SpinStart::relaxed);
  EXPECT_EQ(p.dummy_trs, 100000);
  EXPECT_DOUBLE_EQ(p.slab_mm, 80);
  EXPECT_DOUBLE_EQ(p.slab_edge_mm, 4.5);
  const Protocol s = load_protocol_toml(
      write_toml("spin_steady.toml", "start = \"steady\"\ndummy_trs = 0\nslab_edge_mm = 0\n"));
  EXPECT_EQ(s.start, SpinStart::steady);
  EXPECT_EQ(to_string(SpinStart::steady), "steady");
  EXPECT_EQ(to_string(SpinStart::relaxed), "relaxed");
}

TEST(Protocol, ThinSlabFilesArePresetsWithAnEightyMillimetreSlab) {
  for (const std::string name : {"quick", "fig9"}) {
    const Protocol a =
        resolve_protocol(std::string(PMC_SOURCE_DIR) + "/protocols/" + name + "-thin-slab.toml");
    const Protocol b = preset_protocol(name);
    EXPECT_EQ(a.matrix, b.matrix) << name;
    EXPECT_TRUE(a.voxel_mm.isApprox(b.voxel_mm)) << name;
    EXPECT_DOUBLE_EQ(a.tr_ms, b.tr_ms) << name;
    EXPECT_DOUBLE_EQ(a.fov_mm().z(), 128) << name;
    EXPECT_DOUBLE_EQ(a.slab_mm, 80) << name;
    EXPECT_EQ(a.slab_edge_mm, 0) << name;
    EXPECT_EQ(a.start, SpinStart::steady) << name;
  }
}

TEST(Protocol, BadSpinHistoryValuesNameFileKeyValueAndExpectation) {
  struct Case {
    std::string toml, key_value, expected;  // toml++ prints a string value in single quotes
  };
  const std::string start_rule = "must be \"steady\" or \"relaxed\"";
  const std::string dummy_rule = "must be an integer in 0..100000";
  const Case cases[] = {
      {"start = \"warm\"", "start='warm'", start_rule},
      {"start = \"Steady\"", "start='Steady'", start_rule},
      {"start = 1", "start=1", start_rule},
      {"dummy_trs = -1", "dummy_trs=-1", dummy_rule},
      {"dummy_trs = 100001", "dummy_trs=100001", dummy_rule},
      {"dummy_trs = 10000000000", "dummy_trs=10000000000", dummy_rule},
      {"dummy_trs = 2.5", "dummy_trs=2.5", dummy_rule},
      {"dummy_trs = \"3\"", "dummy_trs='3'", dummy_rule},
      {"slab_edge_mm = -1", "slab_edge_mm=-1", "must be a finite number >= 0 and < slab_mm=128"},
      {"slab_edge_mm = 128", "slab_edge_mm=128", "must be a finite number >= 0 and < slab_mm=128"},
      {"slab_mm = 80\nslab_edge_mm = 80.5", "slab_edge_mm=80.5",
       "must be a finite number >= 0 and < slab_mm=80"},
      {"slab_edge_mm = nan", "slab_edge_mm=nan", "must be a finite number"},
      {"slab_edge_mm = inf", "slab_edge_mm=inf", "must be a finite number"},
      {"slab_edge_mm = \"2\"", "slab_edge_mm='2'", "must be a number"},
  };
  for (const Case& c : cases) {
    std::string path;
    const std::string m = message_of(c.toml, &path);
    EXPECT_EQ(m, "protocol " + path + ": " + c.key_value + " " + c.expected) << c.toml;
  }
  std::string path;
  EXPECT_NE(message_of("slab_edge = 2", &path).find("slab_edge_mm, line_order, start, dummy_trs)"),
            std::string::npos);
  // The ranges are Protocol::validate's, so a preset changed in code meets them too.
  Protocol p = preset_protocol("quick");
  p.dummy_trs = -3;
  EXPECT_THROW(p.validate("test"), pmc::Error);
  p = preset_protocol("quick");
  p.slab_edge_mm = p.slab_mm;
  try {
    p.validate("preset quick");
    ADD_FAILURE() << "no error";
  } catch (const pmc::Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "protocol preset quick: slab_edge_mm=128 must be a finite number >= 0 and < "
              "slab_mm=128");
  }
}
