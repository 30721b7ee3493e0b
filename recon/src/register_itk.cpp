// ITK 5 v4 registration behind register_images(). The only place that converts Image3 (scanner
// frame S) to ITK's LPS physical space and back, through lps_from_scanner / scanner_from_lps.
// GCC 12 reports a spurious -Wnull-dereference inside std::deque as instantiated by ITK's
// optimizers (middle-end warning, not our code): silenced for this file only.
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <cstdlib>
#include <iostream>

#include <itkCenteredTransformInitializer.h>
#include <itkCommand.h>
#include <itkImage.h>
#include <itkImageMaskSpatialObject.h>
#include <itkImageRegistrationMethodv4.h>
#include <itkMattesMutualInformationImageToImageMetricv4.h>
#include <itkMeanSquaresImageToImageMetricv4.h>
#include <itkRegistrationParameterScalesFromPhysicalShift.h>
#include <itkRegularStepGradientDescentOptimizerv4.h>
#include <itkTranslationTransform.h>
#include <itkVersorRigid3DTransform.h>

#include "pmc/error.hpp"
#include "pmc/recon/register.hpp"
#include "register_internal.hpp"
#include "register_itk_parts.hpp"

namespace pmc::recon {
namespace {

using detail::GaussNewtonScales;
using detail::ItkImage;
using detail::LevelMonitor;
using detail::MaskImage;
using detail::MetricBase;
using detail::Optimizer;

template <class PixelT>
typename itk::Image<PixelT, 3>::Pointer to_itk(const Image3& img, const std::vector<PixelT>& data) {
  auto out = itk::Image<PixelT, 3>::New();
  typename itk::Image<PixelT, 3>::RegionType region;
  typename itk::Image<PixelT, 3>::SizeType size;
  for (int d = 0; d < 3; ++d) size[d] = static_cast<itk::SizeValueType>(img.n[d]);
  region.SetSize(size);
  out->SetRegions(region);
  typename itk::Image<PixelT, 3>::SpacingType spacing;
  typename itk::Image<PixelT, 3>::PointType origin;
  typename itk::Image<PixelT, 3>::DirectionType direction;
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
  std::copy(data.begin(), data.end(), out->GetBufferPointer());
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

// On-grid lattice of fixed voxel centres (LPS): deterministic, no jitter.
MetricBase::FixedSampledPointSetType::Pointer regular_points(const ItkImage* fixed, std::array<int, 3> stride) {
  auto points = MetricBase::FixedSampledPointSetType::New();
  points->Initialize();
  const auto size = fixed->GetLargestPossibleRegion().GetSize();
  itk::IdentifierType id = 0;
  ItkImage::IndexType idx;
  for (idx[2] = 0; idx[2] < static_cast<itk::IndexValueType>(size[2]); idx[2] += stride[2])
    for (idx[1] = 0; idx[1] < static_cast<itk::IndexValueType>(size[1]); idx[1] += stride[1])
      for (idx[0] = 0; idx[0] < static_cast<itk::IndexValueType>(size[0]); idx[0] += stride[0]) {
        ItkImage::PointType p;
        fixed->TransformIndexToPhysicalPoint(idx, p);
        points->SetPoint(id++, p);
      }
  return points;
}

struct LevelPlan {
  std::vector<int> shrink;
  std::vector<double> sigmas_voxels;
};

template <class Method>
void configure_levels(Method* method, const Image3& fixed, const LevelPlan& plan) {
  const double min_spacing = fixed.spacing_mm.minCoeff();
  const auto levels = static_cast<unsigned>(plan.shrink.size());
  method->SetNumberOfLevels(levels);
  typename Method::SmoothingSigmasArrayType sigmas;
  sigmas.SetSize(levels);
  for (unsigned l = 0; l < levels; ++l) {
    typename Method::ShrinkFactorsPerDimensionContainerType factors;
    for (int d = 0; d < 3; ++d)
      factors[d] = static_cast<unsigned>(
          std::max(1L, std::lround(plan.shrink[l] * min_spacing / fixed.spacing_mm[d])));
    method->SetShrinkFactorsPerDimension(l, factors);
    sigmas[l] = plan.sigmas_voxels[l] * min_spacing;
  }
  method->SetSmoothingSigmasPerLevel(sigmas);
  method->SetSmoothingSigmasAreSpecifiedInPhysicalUnits(true);
}

struct ItkInputs {
  ItkImage::Pointer fixed;
  ItkImage::Pointer moving;
  MaskImage::Pointer mask;  // null: no mask
};

struct ItkOutcome {
  itk::Matrix<double, 3, 3> matrix_lps;
  itk::Vector<double, 3> offset_lps;
  double metric = 0;
  int iterations = 0;
  std::string stop;
};

Optimizer::Pointer make_optimizer(const RegistrationSettings& s, MetricBase* metric, LevelMonitor* monitor) {
  auto optimizer = Optimizer::New();
  optimizer->SetLearningRate(1.0);  // re-estimated at each level's first iteration
  optimizer->SetMaximumStepSizeInPhysicalUnits(s.max_step_mm);
  optimizer->SetMinimumStepLength(0.0);  // LevelMonitor stops on the physical step instead
  optimizer->SetRelaxationFactor(s.relaxation);
  optimizer->SetGradientMagnitudeTolerance(s.gradient_tolerance);
  optimizer->SetNumberOfIterations(static_cast<itk::SizeValueType>(s.max_iterations_per_level));
  optimizer->SetDoEstimateLearningRateOnce(true);
  optimizer->SetDoEstimateLearningRateAtEachIteration(false);
  if (s.scales == RegistrationScales::kGaussNewtonDiagonal) {
    auto scales = GaussNewtonScales::New();
    scales->SetMetric(metric);
    optimizer->SetScalesEstimator(scales);
  } else {
    auto scales = itk::RegistrationParameterScalesFromPhysicalShift<MetricBase>::New();
    scales->SetMetric(metric);
    optimizer->SetScalesEstimator(scales);
  }
  monitor->max_step_mm = s.max_step_mm;
  monitor->min_step_mm = s.min_step_mm;
  optimizer->AddObserver(itk::IterationEvent(), monitor);
  return optimizer;
}

// Both transforms are affine: read M and the offset off T(0) and T(e_c) − T(0).
template <class TransformT>
void read_affine(const TransformT& transform, ItkOutcome& out) {
  typename TransformT::InputPointType zero;
  zero.Fill(0.0);
  const auto t0 = transform.TransformPoint(zero);
  for (unsigned c = 0; c < 3; ++c) {
    auto e = zero;
    e[c] = 1.0;
    const auto tc = transform.TransformPoint(e);
    out.offset_lps[c] = t0[c];
    for (unsigned r = 0; r < 3; ++r) out.matrix_lps[r][c] = tc[r] - t0[r];
  }
}

template <class TransformT>
ItkOutcome run_method(const ItkInputs& in, const Image3& fixed, const RegistrationSettings& s,
                      const LevelPlan& plan, typename TransformT::Pointer transform) {
  using Method = itk::ImageRegistrationMethodv4<ItkImage, ItkImage, TransformT>;
  auto metric = make_metric(s);
  if (in.mask) {
    auto so = itk::ImageMaskSpatialObject<3>::New();
    so->SetImage(in.mask);
    so->Update();
    metric->SetFixedImageMask(so);
  }
  if (s.sampling == RegistrationSampling::kRegular) {
    metric->SetFixedSampledPointSet(regular_points(in.fixed, s.regular_stride));
    metric->UseSampledPointSetOn();
  }
  auto monitor = LevelMonitor::New();
  auto optimizer = make_optimizer(s, metric, monitor);
  auto method = Method::New();
  method->SetFixedImage(in.fixed);
  method->SetMovingImage(in.moving);
  method->SetMetric(metric);
  method->SetOptimizer(optimizer);
  method->SetInitialTransform(transform);
  method->InPlaceOn();
  method->SetMetricSamplingStrategy(Method::MetricSamplingStrategyEnum::NONE);
  configure_levels(method.GetPointer(), fixed, plan);
  method->Update();

  ItkOutcome out;
  read_affine(*transform, out);
  out.metric = optimizer->GetValue();
  out.iterations = monitor->count;
  out.stop = monitor->converged ? "converged: step below " + std::to_string(s.min_step_mm) + " mm"
                                : optimizer->GetStopConditionDescription();
  return out;
}

RigidPose pose_from_lps(const ItkOutcome& o) {
  Eigen::Matrix3d m;
  Eigen::Vector3d off;
  for (int r = 0; r < 3; ++r) {
    off[r] = o.offset_lps[r];
    for (int c = 0; c < 3; ++c) m(r, c) = o.matrix_lps[r][c];
  }
  const Eigen::Matrix3d P = lps_from_scanner_matrix();
  return {P * m * P, scanner_from_lps(off)};
}

ItkOutcome run_once(const ItkInputs& in, const Image3& fixed, const RegistrationSettings& s,
                    const LevelPlan& plan, const RigidPose* start) {
  using Versor = itk::VersorRigid3DTransform<double>;
  auto versor = Versor::New();
  if (start == nullptr) {
    auto init = itk::CenteredTransformInitializer<Versor, ItkImage, ItkImage>::New();
    init->SetTransform(versor);
    init->SetFixedImage(in.fixed);
    init->SetMovingImage(in.moving);
    init->MomentsOn();
    init->InitializeTransform();
  } else {
    // Continue from an earlier pose (robust passes): same centre as the moments initialiser.
    const Eigen::Matrix3d P = lps_from_scanner_matrix();
    Versor::MatrixType m;
    Versor::OutputVectorType off;
    const Eigen::Matrix3d m_lps = P * start->R_scanner * P;
    const Eigen::Vector3d off_lps = lps_from_scanner(start->t_scanner_mm);
    for (int r = 0; r < 3; ++r) {
      off[r] = off_lps[r];
      for (int c = 0; c < 3; ++c) m[r][c] = m_lps(r, c);
    }
    versor->SetMatrix(m, 1e-6);
    versor->SetOffset(off);
  }
  if (s.mode == RegistrationMode::kRigid) return run_method<Versor>(in, fixed, s, plan, versor);
  auto translation = itk::TranslationTransform<double, 3>::New();
  auto params = translation->GetParameters();
  for (unsigned d = 0; d < 3; ++d) params[d] = versor->GetOffset()[d];
  translation->SetParameters(params);
  return run_method<itk::TranslationTransform<double, 3>>(in, fixed, s, plan, translation);
}

}  // namespace

namespace detail {

RegistrationResult register_itk(const Image3& fixed, const Image3& moving, const RegistrationSettings& s) {
  ItkInputs in{to_itk<float>(fixed, fixed.data), to_itk<float>(moving, moving.data), nullptr};
  const LevelPlan plan{s.shrink_factors, s.smoothing_sigmas_voxels};
  RegistrationResult result;
  try {
    ItkOutcome o = run_once(in, fixed, s, plan, nullptr);
    result.iterations = o.iterations;
    RigidPose pose = pose_from_lps(o);
    for (int pass = 0; pass < s.robust_passes; ++pass) {
      const std::vector<unsigned char> keep = inlier_mask(fixed, resample_rigid(moving, fixed, pose), s.robust_cutoff, s.robust_floor);
      in.mask = to_itk<unsigned char>(fixed, keep);
      o = run_once(in, fixed, s, LevelPlan{{1}, {0.0}}, &pose);
      result.iterations += o.iterations;
      pose = pose_from_lps(o);
    }
    result.pose = pose;
    result.final_metric = o.metric;
    result.stop_condition = o.stop;
  } catch (const itk::ExceptionObject& e) {
    throw runtime_failure(std::string("register: ITK failed: ") + e.GetDescription());
  }
  return result;
}

}  // namespace detail
}  // namespace pmc::recon
