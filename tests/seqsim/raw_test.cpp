#include <gtest/gtest.h>
#include <ismrmrd/dataset.h>
#include <ismrmrd/xml.h>

#include <filesystem>

#include "pmc/core/error.hpp"
#include "pmc/recon/kspace.hpp"
#include "pmc/seqsim/raw_writer.hpp"
#include "test_util.hpp"

using namespace pmc;
using namespace pmc::seqsim;

namespace {

struct Raw {
  ScanPlan plan;
  KSpace ks;
};

Raw make_raw() {
  Protocol p = preset_protocol("quick");
  p.matrix = {16, 8, 4};
  p.validate("test");
  Raw r{plan_fixed(p, {}, Eigen::Matrix3d::Identity()), {}};
  const Eigen::Quaterniond g(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  for (size_t i = 0; i < r.plan.lines.size(); ++i)
    r.plan.lines[i].G = (i % 2 ? g : Eigen::Quaterniond::Identity()).toRotationMatrix();
  r.ks = KSpace{p.n_lines(), 3, p.n_readout(), {}, 0.5, p.n_lines()};
  for (size_t i = 0; i < size_t(r.ks.n_lines * 3 * r.ks.n_samples); ++i)
    r.ks.data.push_back({float(i) * 0.25f, -float(i % 17)});
  return r;
}

}  // namespace

TEST(RawWriter, RoundTripThroughTheIsmrmrdLibrary) {
  const Raw r = make_raw();
  const std::string path = seqsim_test::scratch("roundtrip.h5");
  std::filesystem::remove(path);
  RawInfo info;
  info.fov_centre_mm = Eigen::Vector3d(5, -3, 2);
  write_ismrmrd(path, r.plan, r.ks, info);
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
  ISMRMRD::Dataset d(path.c_str(), "dataset", false);
  std::string xml;
  d.readHeader(xml);
  ISMRMRD::IsmrmrdHeader h;
  ISMRMRD::deserialize(xml.c_str(), h);
  const Protocol& p = r.plan.protocol;
  EXPECT_EQ(h.encoding[0].encodedSpace.matrixSize.x, p.n_readout());
  EXPECT_EQ(h.encoding[0].reconSpace.matrixSize.y, p.matrix[1]);
  EXPECT_FLOAT_EQ(h.encoding[0].encodedSpace.fieldOfView_mm.x, float(2 * p.fov_mm().x()));
  EXPECT_EQ(h.acquisitionSystemInformation->receiverChannels.get(), 3);
  EXPECT_FLOAT_EQ(h.sequenceParameters->TR->at(0), float(p.tr_ms));
  ASSERT_EQ(d.getNumberOfAcquisitions(), uint32_t(r.ks.n_lines));
  for (int i = 0; i < r.ks.n_lines; ++i) {
    ISMRMRD::Acquisition a;
    d.readAcquisition(uint32_t(i), a);
    const LinePlan& l = r.plan.lines[size_t(i)];
    EXPECT_EQ(a.idx().kspace_encode_step_1, l.phase);
    EXPECT_EQ(a.idx().kspace_encode_step_2, l.partition);
    EXPECT_EQ(a.scan_counter(), uint32_t(l.tr));
    EXPECT_FLOAT_EQ(a.user_float()[0], float(l.t_echo_s));
    EXPECT_EQ(a.center_sample(), p.n_readout() / 2);
    const Eigen::Vector3d read_lps = lps_from_scanner(l.G.col(0)),
                          pos_lps = lps_from_scanner(l.G * info.fov_centre_mm);
    for (int c = 0; c < 3; ++c) {
      EXPECT_FLOAT_EQ(a.read_dir()[c], float(read_lps[c]));
      EXPECT_FLOAT_EQ(a.position()[c], float(pos_lps[c]));
    }
    const std::complex<float>* src = r.ks.line(i);
    for (int c = 0; c < 3; ++c)
      for (int n = 0; n < p.n_readout(); ++n)
        ASSERT_EQ(a.data(uint16_t(n), uint16_t(c)), src[c * p.n_readout() + n]);
  }
  ISMRMRD::Acquisition last;
  d.readAcquisition(uint32_t(r.ks.n_lines - 1), last);
  EXPECT_TRUE(last.isFlagSet(ISMRMRD::ISMRMRD_ACQ_LAST_IN_MEASUREMENT));
}

// The spin-history fields enter the header only when they are not the defaults.
TEST(RawWriter, SpinHistoryFieldsOnlyWhenSet) {
  auto header_of = [](const Raw& r, const std::string& name) {
    const std::string path = seqsim_test::scratch(name);
    std::filesystem::remove(path);
    write_ismrmrd(path, r.plan, r.ks, RawInfo{});
    ISMRMRD::Dataset d(path.c_str(), "dataset", false);
    std::string xml;
    d.readHeader(xml);
    return xml;
  };
  Raw r = make_raw();
  const std::string plain = header_of(r, "spin_default.h5");
  for (const char* name : {"slab_edge_mm", "start", "dummy_trs"})
    EXPECT_EQ(plain.find(std::string("<name>") + name + "</name>"), std::string::npos) << name;
  r.plan.protocol.start = SpinStart::relaxed;
  r.plan.protocol.dummy_trs = 20;
  r.plan.protocol.slab_edge_mm = 3;
  ISMRMRD::IsmrmrdHeader h;
  ISMRMRD::deserialize(header_of(r, "spin_set.h5").c_str(), h);
  ASSERT_TRUE(h.userParameters);
  auto has = [](const auto& params, const std::string& name, const auto& value) {
    for (const auto& u : params)
      if (u.name == name) return u.value == value;
    return false;
  };
  EXPECT_TRUE(has(h.userParameters->userParameterString, "start", std::string("relaxed")));
  EXPECT_TRUE(has(h.userParameters->userParameterLong, "dummy_trs", long(20)));
  EXPECT_TRUE(has(h.userParameters->userParameterDouble, "slab_edge_mm", 3.0));
}

// A 6-DOF scan's lines carry their FOV shift in their position (the FOV centre G·c + Δ) and the
// header says dof = 6; a 3-DOF file has no dof parameter. Recon's geometry comes from the first
// line, whose shift is zero.
TEST(RawWriter, SixDofLinesCarryTheirFovShiftInTheirPosition) {
  Raw r = make_raw();
  for (size_t i = 0; i < r.plan.lines.size(); ++i)
    r.plan.lines[i].fov_shift_mm = Eigen::Vector3d(0.5, -0.25, 1.0) * double(i % 5);
  RawInfo info;
  info.fov_centre_mm = Eigen::Vector3d(5, -3, 2);
  info.dof = 6;
  const std::string path = seqsim_test::scratch("six_dof.h5");
  std::filesystem::remove(path);
  write_ismrmrd(path, r.plan, r.ks, info);
  ISMRMRD::Dataset d(path.c_str(), "dataset", false);
  std::string xml;
  d.readHeader(xml);
  ISMRMRD::IsmrmrdHeader h;
  ISMRMRD::deserialize(xml.c_str(), h);
  ASSERT_TRUE(h.userParameters);
  bool dof6 = false;
  for (const auto& u : h.userParameters->userParameterLong) dof6 |= u.name == "dof" && u.value == 6;
  EXPECT_TRUE(dof6);
  for (int i = 0; i < r.ks.n_lines; ++i) {
    ISMRMRD::Acquisition a;
    d.readAcquisition(uint32_t(i), a);
    const LinePlan& l = r.plan.lines[size_t(i)];
    const Eigen::Vector3d pos = lps_from_scanner(l.G * info.fov_centre_mm + l.fov_shift_mm);
    for (int c = 0; c < 3; ++c) ASSERT_FLOAT_EQ(a.position()[c], float(pos[c])) << i;
  }
  const recon::KSpace back = recon::read_ismrmrd(path);
  EXPECT_LE((back.lines.front().position_mm_s - info.fov_centre_mm).norm(), 1e-5);
  const std::string plain = seqsim_test::scratch("three_dof.h5");
  std::filesystem::remove(plain);
  write_ismrmrd(plain, make_raw().plan, r.ks, RawInfo{});
  ISMRMRD::Dataset d3(plain.c_str(), "dataset", false);
  d3.readHeader(xml);
  EXPECT_EQ(xml.find("<name>dof</name>"), std::string::npos);
}

TEST(RawWriter, ReferenceToolReadsIt) {
  const Raw r = make_raw();
  const std::string path = seqsim_test::scratch("timing.h5");
  std::filesystem::remove(path);
  write_ismrmrd(path, r.plan, r.ks, RawInfo{});
  const int rc = std::system(("ismrmrd_read_timing_test " + path + " >/dev/null 2>&1").c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 0);
}

TEST(RawWriter, ProjectReaderReadsItBack) {
  const Raw r = make_raw();
  const std::string path = seqsim_test::scratch("reader.h5");
  std::filesystem::remove(path);
  write_ismrmrd(path, r.plan, r.ks, RawInfo{});
  const recon::KSpace back = recon::read_ismrmrd(path);
  EXPECT_EQ(back.nro, r.ks.n_samples);
  EXPECT_EQ(back.ncoils, 3);
  ASSERT_EQ(back.data.size(), r.ks.data.size());
  EXPECT_TRUE(std::equal(back.data.begin(), back.data.end(), r.ks.data.begin()));
  EXPECT_TRUE(back.lines[1].read_dir_s.isApprox(r.plan.lines[1].G.col(0), 1e-6));
}

TEST(RawWriter, UnwritableOutputIsBadInputAndLeavesNoFile) {
  const Raw r = make_raw();
  try {
    write_ismrmrd("/nonexistent-dir/x.h5", r.plan, r.ks, RawInfo{});
    FAIL() << "no error";
  } catch (const pmc::Error& e) {
    EXPECT_EQ(e.kind(), pmc::ErrorKind::kBadInput);
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x.h5"), std::string::npos);
  }
  EXPECT_FALSE(std::filesystem::exists("/nonexistent-dir/x.h5"));
}
