// The signal equation against a brute-force integral over the object (docs/references.md, "The
// signal equation"): scans of the sphere phantom, read back with the ISMRMRD library, against
// s_c(k, t) = ∫_ball M(x)·c_c(x)·e^{−(t−TE)/T2*}·e^{−i2π(Δf(x)·t + k·x)} dx evaluated in the test
// by Gauss quadrature in spherical coordinates, with M = PD·Ernst(α·B1⁺(x), TR, T1)·e^{−TE/T2*},
// c_c the Biot–Savart receive sensitivity (biot_savart.hpp) and Δf the shim residual (with b0 on,
// and a uniform χ so that the shim is the whole field). Nothing of the engine's raster, fine grid,
// NUFFT, coil table or voxel physics is used.
#include <gtest/gtest.h>
#include <ismrmrd/dataset.h>
#include <ismrmrd/ismrmrd.h>
#include <ismrmrd/xml.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "biot_savart.hpp"
#include "pmc/phantoms/phantom.hpp"
#include "pmc/phantoms/scanner.hpp"
#include "pmc/seqsim/engine.hpp"
#include "pmc/seqsim/protocol.hpp"
#include "pmc/seqsim/raw_writer.hpp"
#include "pmc/seqsim/scan_plan.hpp"

namespace {

using V3 = Eigen::Vector3d;
using cd = std::complex<double>;
constexpr double kPi = std::numbers::pi;
// Quadrature nodes in r, cos θ and φ. The scan's |k| ≤ 0.095 cycles/mm gives phases up to
// 2π|k|R ≈ 30 rad over the ball: 20 × 28 × 48 nodes reproduce its closed-form transform to 2e-10
// (16 × 24 × 40: 1.3e-6), and the figures below do not change in their third digit at 28 × 40 × 72.
constexpr int QR = 20, QM = 28, QP = 48;

// Gauss–Legendre nodes and weights on [−1, 1] (Newton on P_n from the Chebyshev guesses).
void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w) {
  x.assign(size_t(n), 0);
  w.assign(size_t(n), 0);
  for (int i = 0; i < n; ++i) {
    double z = std::cos(kPi * (i + 0.75) / (n + 0.5)), dp = 0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1, p1 = z;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (z * p1 - p0) / (z * z - 1);
      const double dz = p1 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-16) break;
    }
    x[size_t(i)] = z;
    w[size_t(i)] = 2 / ((1 - z * z) * dp * dp);
  }
}

struct Node {
  V3 x;
  double w;
};

// ∫_{|x|<R} f dx ≈ Σ w f(x): Gauss–Legendre in r (weight r²) and in cos θ, the midpoint rule in φ
// (exact for trigonometric polynomials of degree < nphi). The boundary is the sphere itself, so the
// rule converges spectrally for a smooth integrand: no staircase, no partial-volume model.
std::vector<Node> ball_quadrature(double R, int nr, int nmu, int nphi) {
  std::vector<double> xr, wr, xm, wm;
  gauss_legendre(nr, xr, wr);
  gauss_legendre(nmu, xm, wm);
  std::vector<Node> q;
  for (int a = 0; a < nr; ++a) {
    const double r = 0.5 * R * (1 + xr[size_t(a)]), w_r = 0.5 * R * wr[size_t(a)] * r * r;
    for (int b = 0; b < nmu; ++b) {
      const double mu = xm[size_t(b)], s = std::sqrt(1 - mu * mu);
      for (int c = 0; c < nphi; ++c) {
        const double phi = 2 * kPi * (c + 0.5) / nphi;
        q.push_back({r * V3(s * std::cos(phi), s * std::sin(phi), mu),
                     w_r * wm[size_t(b)] * 2 * kPi / nphi});
      }
    }
  }
  return q;
}

std::string scratch(const std::string& name) {
  const auto dir = std::filesystem::path(PMC_BINARY_DIR) / "test_reference_scratch";
  std::filesystem::create_directories(dir);
  return (dir / (std::to_string(::getpid()) + "-" + name)).string();
}

// One scan as the ISMRMRD file holds it: per acquisition its k-space coordinates (from the header's
// encoding and the acquisition's directions) and its samples.
struct Raw {
  int nro = 0, ncoils = 0;
  double te_s = 0, tr_ms = 0, flip_deg = 0, dwell_s = 0, fov_read_mm = 0;
  int centre_sample = 0;
  std::vector<V3> read_dir, kpe;      // per line: read direction (scanner) and k of phase+partition
  std::vector<std::vector<cd>> data;  // per line: data[c·nro + n]
};

V3 scanner_from_lps(const float (&v)[3]) { return V3(-v[0], -v[1], v[2]); }

Raw read_raw(const std::string& path) {
  ISMRMRD::Dataset d(path.c_str(), "dataset", false);
  std::string xml;
  d.readHeader(xml);
  ISMRMRD::IsmrmrdHeader h;
  ISMRMRD::deserialize(xml.c_str(), h);
  const auto& e = h.encoding.at(0);
  Raw r;
  r.te_s = double(h.sequenceParameters->TE->at(0)) * 1e-3;
  r.tr_ms = h.sequenceParameters->TR->at(0);
  r.flip_deg = h.sequenceParameters->flipAngle_deg->at(0);
  // The read axis: k = (n − centre_sample)/FOV_encoded (the readout samples the oversampled FOV).
  r.fov_read_mm = e.encodedSpace.fieldOfView_mm.x;
  const double fov_pe = e.encodedSpace.fieldOfView_mm.y, fov_par = e.encodedSpace.fieldOfView_mm.z;
  const int c1 = e.encodingLimits.kspace_encoding_step_1->center,
            c2 = e.encodingLimits.kspace_encoding_step_2->center;
  const auto n = d.getNumberOfAcquisitions();
  ISMRMRD::Acquisition acq;
  for (uint32_t i = 0; i < n; ++i) {
    d.readAcquisition(i, acq);
    r.nro = acq.number_of_samples();
    r.ncoils = acq.active_channels();
    r.centre_sample = acq.center_sample();
    r.dwell_s = double(acq.sample_time_us()) * 1e-6;
    const V3 pe = scanner_from_lps(acq.phase_dir()), sl = scanner_from_lps(acq.slice_dir());
    r.read_dir.push_back(scanner_from_lps(acq.read_dir()));
    r.kpe.push_back((acq.idx().kspace_encode_step_1 - c1) / fov_pe * pe +
                    (acq.idx().kspace_encode_step_2 - c2) / fov_par * sl);
    r.data.emplace_back(acq.getDataPtr(), acq.getDataPtr() + size_t(r.nro) * size_t(r.ncoils));
  }
  return r;
}

// The sphere phantom as it is documented: one ball of radius 50 mm at the origin, one tissue.
struct Ball {
  double radius_mm = 0, amplitude = 0;
  pmc::phantoms::Tissue tissue;
};
Ball sphere_of(const pmc::phantoms::Phantom& ph) {
  EXPECT_EQ(ph.primitives.size(), 1u);
  const auto& prim = ph.primitives.at(0);
  EXPECT_EQ(prim.kind, pmc::phantoms::ShapeKind::kEllipsoid);
  EXPECT_EQ(prim.centre_mm, V3::Zero());
  EXPECT_EQ(prim.semi_axes_mm, V3::Constant(50.0));
  return {50.0, prim.amplitude, ph.tissues.at(size_t(prim.tissue))};
}

struct Terms {
  bool coils = false, b0 = false, b1 = false, t2star = false;
};

struct Reference {
  Eigen::MatrixXcd s;           // (coil, sample) × line
  double quadrature_error = 0;  // the rule on the ball's own transform, normwise
};

// s[(c, n)][line] = Σ_nodes w·M(x)·c_c(x)·e^{−(t_n−TE)/T2*}·e^{−i2π(Δf(x)·t_n + k·x)}, t_n = TE +
// (n − centre)·dwell, k from the file. The k-space phase factors along the read axis and across the
// lines separate, so the sum is one complex matrix product (coils·samples × nodes)·(nodes × lines).
Reference reference_signal(const Raw& raw, const Ball& ball,
                           const pmc::phantoms::ScannerGeometry& scanner, const Terms& on) {
  std::vector<reference::Wire> wires;
  for (const auto& loop : reference::loops_of(scanner)) wires.emplace_back(loop, 256);
  const int ncoils = raw.ncoils, nro = raw.nro, nl = int(raw.data.size());
  const std::vector<Node> q = ball_quadrature(ball.radius_mm, QR, QM, QP);
  const int nv = int(q.size());
  const auto& tissue = ball.tissue;
  const double e1 = std::exp(-raw.tr_ms / tissue.t1_ms), r2s = 1e3 / tissue.t2star_ms;
  const double alpha = raw.flip_deg * kPi / 180;
  const V3 rd = raw.read_dir.at(0);
  for (const V3& d : raw.read_dir) EXPECT_EQ(d, rd);
  // One more block of rows: the bare rule Σ w·e^{−i2πk·x}, against the ball's closed-form
  // transform 4πR³(sin z − z cos z)/z³, z = 2π|k|R, at every sample of the scan.
  Eigen::MatrixXcd A((ncoils + 1) * nro, nv), B(nv, nl);
  std::vector<cd> sens(size_t(ncoils), 1.0);
  for (int v = 0; v < nv; ++v) {
    const V3& x = q[size_t(v)].x;
    const double b1 = on.b1 ? 1 + scanner.b1_linear_per_mm.dot(x) +
                                  scanner.b1_gradient_per_mm * x.z() +
                                  scanner.b1_quadratic_per_mm2 * x.squaredNorm()
                            : 1.0;
    const double a = alpha * b1;
    const double m = ball.amplitude * tissue.pd * std::sin(a) * (1 - e1) / (1 - std::cos(a) * e1) *
                     std::exp(-raw.te_s * r2s);
    const double df = on.b0 ? scanner.shim_offset_hz + scanner.shim_linear_hz_per_mm.dot(x) +
                                  x.dot(scanner.shim_quadratic_hz_per_mm2 * x)
                            : 0.0;
    if (on.coils)
      for (int c = 0; c < ncoils; ++c) sens[size_t(c)] = wires.at(size_t(c)).sensitivity(x);
    for (int n = 0; n < nro; ++n) {
      const double t = raw.te_s + (n - raw.centre_sample) * raw.dwell_s;
      const double k_read = (n - raw.centre_sample) / raw.fov_read_mm;
      const cd e = q[size_t(v)].w * m *
                   std::polar(std::exp(-(t - raw.te_s) * (on.t2star ? r2s : 0.0)),
                              -2 * kPi * (df * t + k_read * rd.dot(x)));
      for (int c = 0; c < ncoils; ++c) A(c * nro + n, v) = e * sens[size_t(c)];
      A(ncoils * nro + n, v) = std::polar(q[size_t(v)].w, -2 * kPi * k_read * rd.dot(x));
    }
    for (int l = 0; l < nl; ++l) B(v, l) = std::polar(1.0, -2 * kPi * raw.kpe[size_t(l)].dot(x));
  }
  const Eigen::MatrixXcd S = A * B;
  const double R = ball.radius_mm;
  double num = 0, den = 0;
  for (int l = 0; l < nl; ++l)
    for (int n = 0; n < nro; ++n) {
      const V3 k = (n - raw.centre_sample) / raw.fov_read_mm * rd + raw.kpe[size_t(l)];
      const double z = 2 * kPi * k.norm() * R;
      const double f = z < 1e-3
                           ? 4 * kPi * R * R * R / 3 * (1 - z * z / 10)
                           : 4 * kPi * R * R * R * (std::sin(z) - z * std::cos(z)) / (z * z * z);
      num += std::norm(S(ncoils * nro + n, l) - f);
      den += f * f;
    }
  return {S.topRows(ncoils * nro), std::sqrt(num / den)};
}

// Relative L2 error per coil, ‖s_scan − s_ref‖₂/‖s_ref‖₂ over all its samples.
std::vector<double> per_coil_error(const Raw& raw, const Eigen::MatrixXcd& ref) {
  std::vector<double> e;
  for (int c = 0; c < raw.ncoils; ++c) {
    double num = 0, den = 0;
    for (size_t l = 0; l < raw.data.size(); ++l)
      for (int n = 0; n < raw.nro; ++n) {
        const cd r = ref(c * raw.nro + n, long(l)), got = raw.data[l][size_t(c * raw.nro + n)];
        num += std::norm(got - r);
        den += std::norm(r);
      }
    e.push_back(std::sqrt(num / den));
  }
  return e;
}

// 16 × 16 × 8 of 8 × 8 × 14 mm (FOV 128 × 128 × 112: the sphere fits in x and y; z is
// undersampled, which k-space does not mind), a long readout (100 Hz/pixel: 10 ms, TE 10 ms) so
// that decay and off-resonance act along it, flip 15°, TR 20 ms.
constexpr const char* kProtocol =
    "preset = \"quick\"\nname = \"sigref\"\nmatrix = [16, 16, 8]\nvoxel_mm = [8, 8, 14]\n"
    "tr_ms = 20\nte_ms = 10\nflip_deg = 15\nbandwidth_hz_per_pixel = 100\n";
constexpr int kCoils = 3;

TEST(SignalReference, ScanOfTheSphereEqualsTheBruteForceSignalIntegral) {
  const auto t0 = std::chrono::steady_clock::now();
  const Ball ball = sphere_of(pmc::phantoms::make_phantom("sphere"));
  const std::string toml = scratch("sigref.toml"), out = scratch("sigref.h5");
  std::ofstream(toml) << kProtocol;
  // b0 is off here: the product's susceptibility field of the sphere is not the physics' zero
  // (see SignalReference.OffResonanceOfTheShimResidual and docs/references.md).
  const std::string cmd = std::string(PMCSIM_EXE) + " scan --protocol " + toml +
                          " --phantom sphere --motion stationary --coils " +
                          std::to_string(kCoils) + " --effects coils,b1,t2star -o " + out +
                          " >/dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const Raw raw = read_raw(out);
  std::filesystem::remove(out);
  std::filesystem::remove(toml);
  ASSERT_EQ(raw.ncoils, kCoils);
  ASSERT_EQ(raw.data.size(), 128u);
  const Reference ref = reference_signal(
      raw, ball, pmc::phantoms::ScannerGeometry::defaults(kCoils), {true, false, true, true});
  const std::vector<double> e = per_coil_error(raw, ref.s);
  std::printf("reference: the rule on the ball's closed-form transform %.1e (bound 1e-8)\n",
              ref.quadrature_error);
  EXPECT_LT(ref.quadrature_error, 1e-8);  // a floor for the comparison below, not a tight figure
  for (int c = 0; c < kCoils; ++c)
    std::printf(
        "signal equation, pmcsim scan (coils,b1,t2star) vs brute-force integral: coil %d "
        "relative L2 %.2e (bound 5e-3)\n",
        c, e[size_t(c)]);
  std::printf("  (%.1f s)\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  // Expected: the raster's floor. Measured by hand with one effect at a time against the matching
  // reference: none 1.5e-3 (partial volume of the ss = 3 raster at h = 2 mm; docs/engine.md gives
  // 1.4e-3 at ss = 4 and 4.6e-3 at ss = 2 for the ellipsoids), b1 1.5e-3, coils 1.7–1.9e-3 (the
  // 4 mm coil table), t2star 2.0e-3 (the L = 4 readout segments interpolate e^{−t/T2*} linearly).
  for (double x : e) EXPECT_LT(x, 5e-3);
}

// Off-resonance: `pmcsim scan` has no shim-only switch, and b0 adds the phantom's susceptibility
// field, which for the product's discretised sphere is not the physics' zero inside it (see
// docs/references.md). So this case gives the sphere air's susceptibility: χ is then uniform and
// the field is exactly the shim residual, a known Δf(x). The call under test is the engine's
// production entry point, `seqsim::simulate`, on the same protocol (read from the same TOML), its
// output written and read back as ISMRMRD.
TEST(SignalReference, OffResonanceOfTheShimResidual) {
  const auto t0 = std::chrono::steady_clock::now();
  pmc::phantoms::Phantom ph = pmc::phantoms::make_phantom("sphere");
  for (auto& t : ph.tissues) t.chi_ppm = ph.tissues.at(0).chi_ppm;
  const Ball ball = sphere_of(ph);
  const std::string toml = scratch("sigref-b0.toml"), out = scratch("sigref-b0.h5");
  std::ofstream(toml) << kProtocol;
  const auto scanner = pmc::phantoms::ScannerGeometry::defaults(kCoils);
  pmc::seqsim::EngineOptions o;
  o.physics.effects = pmc::seqsim::Effects::parse("coils,b0,b1,t2star");
  o.physics.n_coils = kCoils;
  const pmc::seqsim::ScanPlan plan =
      pmc::seqsim::plan_fixed(pmc::seqsim::resolve_protocol(toml), {}, Eigen::Matrix3d::Identity());
  pmc::seqsim::RawInfo info;
  info.phantom = "sphere";
  info.effects = o.physics.effects.str();
  pmc::seqsim::write_ismrmrd(out, plan, pmc::seqsim::simulate(plan, ph, scanner, o), info);
  const Raw raw = read_raw(out);
  std::filesystem::remove(out);
  std::filesystem::remove(toml);
  ASSERT_EQ(raw.ncoils, kCoils);
  const Reference with = reference_signal(raw, ball, scanner, {true, true, true, true});
  const Reference without = reference_signal(raw, ball, scanner, {true, false, true, true});
  const std::vector<double> e = per_coil_error(raw, with.s), e_off = per_coil_error(raw, without.s);
  double df_min = 1e9, df_max = -1e9;
  for (const Node& n : ball_quadrature(ball.radius_mm, QR, QM, QP)) {
    const V3& x = n.x;
    const double df = scanner.shim_offset_hz + scanner.shim_linear_hz_per_mm.dot(x) +
                      x.dot(scanner.shim_quadratic_hz_per_mm2 * x);
    df_min = std::min(df_min, df);
    df_max = std::max(df_max, df);
  }
  std::printf("shim residual over the ball %.2f to %.2f Hz\n", df_min, df_max);
  for (int c = 0; c < kCoils; ++c)
    std::printf(
        "signal equation, simulate (coils,b0,b1,t2star; uniform chi) vs brute-force "
        "integral: coil %d relative L2 %.2e (bound 5e-3; against the reference without "
        "the off-resonance %.2e)\n",
        c, e[size_t(c)], e_off[size_t(c)]);
  std::printf("  (%.1f s)\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  for (int c = 0; c < kCoils; ++c) {
    EXPECT_LT(e[size_t(c)], 5e-3);
    EXPECT_GT(e_off[size_t(c)], 10 * e[size_t(c)]) << "the off-resonance must be exercised";
  }
}

}  // namespace
