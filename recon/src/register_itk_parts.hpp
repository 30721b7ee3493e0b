#pragma once
// Private to register_itk.cpp: ITK types, the per-level step monitor and the Gauss–Newton scales.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <vector>

#include <itkCommand.h>
#include <itkImage.h>
#include <itkImageToImageMetricv4.h>
#include <itkRegistrationParameterScalesFromPhysicalShift.h>
#include <itkRegularStepGradientDescentOptimizerv4.h>

namespace pmc::recon::detail {

using ItkImage = itk::Image<float, 3>;
using MaskImage = itk::Image<unsigned char, 3>;
using Optimizer = itk::RegularStepGradientDescentOptimizerv4<double>;
using MetricBase = itk::ImageToImageMetricv4<ItkImage, ItkImage, ItkImage, double>;

// Counts a level's iterations and stops it once the step has relaxed below min_step_mm: the
// learning rate is estimated at the level's first iteration so that the first step moves the image
// by at most max_step_mm (the level's first_step_mm), hence step/rate is the shift relative to
// that.
class LevelMonitor : public itk::Command {
 public:
  using Self = LevelMonitor;
  using Pointer = itk::SmartPointer<Self>;
  itkNewMacro(Self) void Execute(itk::Object* o, const itk::EventObject& e) override {
    auto* opt = dynamic_cast<Optimizer*>(o);
    if (opt == nullptr || !itk::IterationEvent().CheckEvent(&e)) return;
    ++count;
    if (trace)
      std::cerr << "register: it " << count << " metric " << opt->GetValue() << " shift_mm "
                << shift_mm(*opt) << " " << opt->GetCurrentPosition() << "\n";
    converged = shift_mm(*opt) < min_step_mm;
    if (converged) opt->StopOptimization();
  }
  void Execute(const itk::Object*, const itk::EventObject&) override {}
  double shift_mm(const Optimizer& opt) const {
    return opt.GetLearningRate() > 0
               ? max_step_mm * opt.GetCurrentStepLength() / opt.GetLearningRate()
               : 0.0;
  }
  int count = 0;
  bool converged = false;
  bool trace = std::getenv("PMC_REGISTER_TRACE") != nullptr;
  double max_step_mm = 1;
  double min_step_mm = 0;
};

// Parameter scales = the Gauss–Newton diagonal Σ (∇I_fixed · ∂T/∂p_i)² over the fixed image, so
// that weakly constrained parameters (a roll about the long axis of an elongated object) are not
// starved by RegularStep's normalised step; the step length stays the physical-shift estimate.
class GaussNewtonScales : public itk::RegistrationParameterScalesFromPhysicalShift<MetricBase> {
 public:
  using Self = GaussNewtonScales;
  using Pointer = itk::SmartPointer<Self>;
  itkNewMacro(Self) void EstimateScales(ScalesType& scales) override {
    const ItkImage* img = this->m_Metric->GetFixedImage();
    const auto* transform = this->m_Metric->GetMovingTransform();
    const auto size = img->GetBufferedRegion().GetSize();
    const std::array<long, 3> n{static_cast<long>(size[0]), static_cast<long>(size[1]),
                                static_cast<long>(size[2])};
    const float* buf = img->GetBufferPointer();
    const auto np = transform->GetNumberOfParameters();
    std::vector<double> sum(np, 0.0);
    const long stride =
        std::max(1L, std::lround(std::cbrt(static_cast<double>(n[0] * n[1] * n[2]) / 2e5)));
    JacobianType jac;
    ItkImage::IndexType idx;
    for (idx[2] = 1; idx[2] < n[2] - 1; idx[2] += stride)
      for (idx[1] = 1; idx[1] < n[1] - 1; idx[1] += stride)
        for (idx[0] = 1; idx[0] < n[0] - 1; idx[0] += stride) {
          const long v = idx[0] + n[0] * (idx[1] + n[1] * idx[2]);
          itk::CovariantVector<double, 3> g_index;
          const long step[3] = {1, n[0], n[0] * n[1]};
          for (int d = 0; d < 3; ++d)
            g_index[d] =
                0.5 *
                (static_cast<double>(buf[v + step[d]]) - static_cast<double>(buf[v - step[d]])) /
                img->GetSpacing()[d];
          if (g_index.GetSquaredNorm() == 0) continue;
          itk::CovariantVector<double, 3> g_phys;
          img->TransformLocalVectorToPhysicalVector(g_index, g_phys);
          ItkImage::PointType p;
          img->TransformIndexToPhysicalPoint(idx, p);
          transform->ComputeJacobianWithRespectToParameters(p, jac);
          for (unsigned i = 0; i < np; ++i) {
            double dot = 0;
            for (unsigned d = 0; d < 3; ++d) dot += g_phys[d] * jac(d, i);
            sum[i] += dot * dot;
          }
        }
    const double peak = *std::max_element(sum.begin(), sum.end());
    scales.SetSize(np);
    for (unsigned i = 0; i < np; ++i) scales[i] = std::max(sum[i], 1e-12 * peak + 1e-300);
  }
};

}  // namespace pmc::recon::detail
