// ITK 5 v4 registration behind register_images(). The only place that converts Image3 (scanner
// frame S) to ITK's LPS physical space and back, through lps_from_scanner / scanner_from_lps.
// The pyramid is driven here, level by level (metric + optimizer, no ImageRegistrationMethodv4):
// each level gets its own shrunk images, sample points, first step and stopping step, and the
// transform object carries over from level to level.
// GCC 12 reports a spurious -Wnull-dereference inside std::deque as instantiated by ITK's
// optimizers (middle-end warning, not our code): silenced for this file only.
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include <itkCenteredTransformInitializer.h>
#include <itkImage.h>
#include <itkMattesMutualInformationImageToImageMetricv4.h>
#include <itkMeanSquaresImageToImageMetricv4.h>
#include <itkRegistrationParameterScalesFromPhysicalShift.h>
#include <itkRegularStepGradientDescentOptimizerv4.h>
#include <itkTranslationTransform.h>
#include <itkVersorRigid3DTransform.h>

#include "pmc/core/error.hpp"
#include "pmc/recon/register.hpp"
#include "register_internal.hpp"
#include "register_itk_parts.hpp"

namespace pmc::recon {
namespace {

using detail::GaussNewtonScales;
using detail::ItkImage;
using detail::LevelMonitor;
using detail::MetricBase;
using detail::Optimizer;
using Versor = itk::VersorRigid3DTransform<double>;
using Translation = itk::TranslationTransform<double, 3>;
using PointSet = MetricBase::FixedSampledPointSetType;

ItkImage::Pointer to_itk(const Image3& img) {
  auto out = ItkImage::New();
  ItkImage::RegionType region;
  ItkImage::SizeType size;
  for (int d = 0; d < 3; ++d) size[d] = static_cast<itk::SizeValueType>(img.n[d]);
  region.SetSize(size);
  out->SetRegions(region);
  ItkImage::SpacingType spacing;
  ItkImage::PointType origin;
  ItkImage::DirectionType direction;
  const Eigen::Vector3d origin_lps = lps_from_scanner(img.origin_mm);
  const Eigen::Matrix3d direction_lps = lps_from_scanner_matrix() * img.direction;
  for (int r = 0; r < 3; ++r) {
    spacing[r] = img.spacing_mm[r];
    origin[r] = origin_lps[r];
    for (int c = 0; c < 3; ++c) direction[r][c] = direction_lps(r, c);
  }
  out->SetSpacing(spacing);
  out->SetOrigin(origin);
  out->SetDirection(direction);
  out->Allocate();
  std::copy(img.data.begin(), img.data.end(), out->GetBufferPointer());
  return out;
}

MetricBase::Pointer make_metric(const RegistrationSettings& s) {
  if (s.metric == RegistrationMetric::kMattesMutualInformation) {
    auto m = itk::MattesMutualInformationImageToImageMetricv4<ItkImage, ItkImage>::New();
    m->SetNumberOfHistogramBins(static_cast<itk::SizeValueType>(s.mattes_bins));
    return m;
  }
  return itk::MeanSquaresImageToImageMetricv4<ItkImage, ItkImage>::New().GetPointer();
}

// One pyramid level: its images and the fixed voxel centres (LPS) the metric visits.
struct Level {
  ItkImage::Pointer fixed, moving;
  PointSet::Pointer points;
  double first_step_mm = 1, min_step_mm = 0.01;
};

std::array<int, 3> shrink_per_axis(const Image3& fixed, int shrink) {
  const double min_spacing = fixed.spacing_mm.minCoeff();
  std::array<int, 3> f{};
  for (int d = 0; d < 3; ++d)
    f[d] = static_cast<int>(std::max(1L, std::lround(shrink * min_spacing / fixed.spacing_mm[d])));
  return f;
}

// Voxels of the level grid (every stride-th) whose full-resolution voxel is in keep (empty: all).
PointSet::Pointer sample_points(const Image3& level, const std::array<int, 3>& factors,
                                const std::array<int, 3>& stride, const Image3& full,
                                const std::vector<unsigned char>& keep) {
  auto points = PointSet::New();
  points->Initialize();
  itk::IdentifierType id = 0;
  for (int k = 0; k < level.n[2]; k += stride[2])
    for (int j = 0; j < level.n[1]; j += stride[1])
      for (int i = 0; i < level.n[0]; i += stride[0]) {
        if (!keep.empty() && !keep[full.index(i * factors[0], j * factors[1], k * factors[2])])
          continue;
        const Eigen::Vector3d p = lps_from_scanner(level.position_mm(i, j, k));
        PointSet::PointType q;
        for (int d = 0; d < 3; ++d)
          q[static_cast<unsigned>(d)] = static_cast<PointSet::PointType::ValueType>(p[d]);
        points->SetPoint(id++, q);
      }
  if (id == 0) throw bad_input("register: no fixed voxel left to sample (object region empty)");
  return points;
}

Level make_level(const Image3& fixed, const Image3& moving, const RegistrationSettings& s,
                 std::size_t l, const std::vector<unsigned char>& keep) {
  const auto factors = shrink_per_axis(fixed, s.shrink_factors[l]);
  const double sigma_mm = s.smoothing_sigmas_voxels[l] * fixed.spacing_mm.minCoeff();
  const Image3 f = detail::smooth_and_shrink(fixed, sigma_mm, factors);
  const bool full_res = factors == std::array<int, 3>{1, 1, 1};
  const std::array<int, 3> stride = s.sampling == RegistrationSampling::kRegular && full_res
                                        ? s.regular_stride
                                        : std::array<int, 3>{1, 1, 1};
  return {to_itk(f), to_itk(detail::smooth_and_shrink(moving, sigma_mm, factors)),
          sample_points(f, factors, stride, fixed, keep), s.first_step_mm[l], s.min_step_mm[l]};
}

Optimizer::Pointer make_optimizer(const RegistrationSettings& s, MetricBase* metric,
                                  const Level& level, LevelMonitor* monitor) {
  auto optimizer = Optimizer::New();
  optimizer->SetMetric(metric);
  optimizer->SetLearningRate(1.0);  // estimated at the first iteration
  optimizer->SetMaximumStepSizeInPhysicalUnits(level.first_step_mm);
  optimizer->SetMinimumStepLength(0.0);  // LevelMonitor stops on the physical step instead
  optimizer->SetRelaxationFactor(s.relaxation);
  optimizer->SetGradientMagnitudeTolerance(s.gradient_tolerance);
  optimizer->SetNumberOfIterations(static_cast<itk::SizeValueType>(s.max_iterations_per_level));
  optimizer->SetDoEstimateLearningRateOnce(true);
  optimizer->SetDoEstimateLearningRateAtEachIteration(false);
  optimizer->SetNumberOfWorkUnits(static_cast<itk::ThreadIdType>(s.threads));
  if (s.scales == RegistrationScales::kGaussNewtonDiagonal) {
    auto scales = GaussNewtonScales::New();
    scales->SetMetric(metric);
    optimizer->SetScalesEstimator(scales);
  } else {
    auto scales = itk::RegistrationParameterScalesFromPhysicalShift<MetricBase>::New();
    scales->SetMetric(metric);
    optimizer->SetScalesEstimator(scales);
  }
  monitor->max_step_mm = level.first_step_mm;
  monitor->min_step_mm = level.min_step_mm;
  optimizer->AddObserver(itk::IterationEvent(), monitor);
  return optimizer;
}

struct ItkOutcome {
  double metric = 0;
  int iterations = 0;
  std::string stop;
};

// Optimises transform in place on one level; adds to out.
void run_level(const Level& level, MetricBase::MovingTransformType* transform,
               const RegistrationSettings& s, ItkOutcome& out) {
  auto metric = make_metric(s);
  metric->SetFixedImage(level.fixed);
  metric->SetMovingImage(level.moving);
  metric->SetMovingTransform(transform);
  metric->SetFixedSampledPointSet(level.points);
  metric->SetUseSampledPointSet(true);
  metric->SetMaximumNumberOfWorkUnits(static_cast<itk::ThreadIdType>(s.threads));
  metric->Initialize();
  auto monitor = LevelMonitor::New();
  auto optimizer = make_optimizer(s, metric, level, monitor);
  optimizer->StartOptimization();
  out.metric = optimizer->GetValue();
  out.iterations += monitor->count;
  out.stop = monitor->converged
                 ? "converged: step below " + std::to_string(level.min_step_mm) + " mm"
                 : optimizer->GetStopConditionDescription();
}

// Both transforms are affine: read M and the offset off T(0) and T(e_c) − T(0), LPS → scanner.
RigidPose pose_of(const MetricBase::MovingTransformType& transform) {
  MetricBase::MovingTransformType::InputPointType zero;
  zero.Fill(0.0);
  const auto t0 = transform.TransformPoint(zero);
  Eigen::Matrix3d m;
  Eigen::Vector3d off;
  for (unsigned c = 0; c < 3; ++c) {
    auto e = zero;
    e[c] = 1.0;
    const auto tc = transform.TransformPoint(e);
    off[c] = t0[c];
    for (unsigned r = 0; r < 3; ++r) m(r, c) = tc[r] - t0[r];
  }
  const Eigen::Matrix3d P = lps_from_scanner_matrix();
  return {P * m * P, scanner_from_lps(off)};
}

// Centred moments initialisation (never the true pose); translation mode keeps its offset only.
MetricBase::MovingTransformType::Pointer initial_transform(const Image3& fixed,
                                                           const Image3& moving,
                                                           RegistrationMode mode) {
  auto versor = Versor::New();
  auto init = itk::CenteredTransformInitializer<Versor, ItkImage, ItkImage>::New();
  init->SetTransform(versor);
  init->SetFixedImage(to_itk(fixed));
  init->SetMovingImage(to_itk(moving));
  init->MomentsOn();
  init->InitializeTransform();
  if (mode == RegistrationMode::kRigid) return versor.GetPointer();
  auto translation = Translation::New();
  auto params = translation->GetParameters();
  for (unsigned d = 0; d < 3; ++d) params[d] = versor->GetOffset()[d];
  translation->SetParameters(params);
  return translation.GetPointer();
}

// region ∧ ¬(outliers dilated by margin_mm): an outlier's partial-volume rim, and the reach the
// metric's moving-gradient filter (ITK's default, σ = the largest spacing) gives it, are outliers
// too, though their residuals are smaller. Measured (tests): a 2σ margin.
std::vector<unsigned char> inliers_in(const std::vector<unsigned char>& region,
                                      const std::vector<unsigned char>& keep, const Image3& grid,
                                      double margin_mm) {
  std::vector<unsigned char> out(keep.size());
  for (std::size_t v = 0; v < keep.size(); ++v) out[v] = keep[v] ? 0 : 1;
  detail::dilate_mm(out, grid, margin_mm);
  for (std::size_t v = 0; v < keep.size(); ++v) out[v] = !out[v] && (region.empty() || region[v]);
  return out;
}

}  // namespace

namespace detail {

RegistrationResult register_itk(const Image3& fixed, const Image3& moving,
                                const RegistrationSettings& s) {
  RegistrationResult result;
  try {
    auto transform = initial_transform(fixed, moving, s.mode);
    const std::vector<unsigned char> region = s.region == RegistrationRegion::kObject
                                                  ? object_region(fixed, s.mask_margin_mm)
                                                  : std::vector<unsigned char>{};
    ItkOutcome o;
    for (std::size_t l = 0; l < s.shrink_factors.size(); ++l)
      run_level(make_level(fixed, moving, s, l, region), transform, s, o);
    // Each robust pass re-runs the whole pyramid without the outliers: the plain pose can be
    // degrees off, more than the finest level's small steps would travel.
    for (int pass = 0; pass < s.robust_passes; ++pass) {
      const Image3 warped = resample_rigid(moving, fixed, pose_of(*transform));
      const auto keep =
          inliers_in(region, inlier_mask(fixed, warped, s.robust_cutoff, s.robust_floor), fixed,
                     2.0 * fixed.spacing_mm.maxCoeff());
      for (std::size_t l = 0; l < s.shrink_factors.size(); ++l)
        run_level(make_level(fixed, moving, s, l, keep), transform, s, o);
    }
    result.pose = pose_of(*transform);
    result.iterations = o.iterations;
    result.final_metric = o.metric;
    result.stop_condition = o.stop;
  } catch (const itk::ExceptionObject& e) {
    throw runtime_failure(std::string("register: ITK failed: ") + e.GetDescription());
  }
  return result;
}

}  // namespace detail
}  // namespace pmc::recon
