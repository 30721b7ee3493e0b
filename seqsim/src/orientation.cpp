#include "pmc/seqsim/orientation.hpp"

#include "pmc/core/error.hpp"

namespace pmc::seqsim {
namespace {

class NoCorrection final : public OrientationSource {
 public:
  Eigen::Quaterniond rotation(const TrTiming&) override { return Eigen::Quaterniond::Identity(); }
  std::string name() const override { return "none"; }
};

class TruthCorrection final : public OrientationSource {
 public:
  TruthCorrection(phantoms::Trajectory truth, double t0_s)
      : truth_(std::move(truth)),
        q_ref_(truth_.at(t0_s).q_scanner_from_object),
        t_ref_(translation(truth_.at(t0_s))) {}
  Eigen::Quaterniond rotation(const TrTiming& t) override {
    const phantoms::Pose pose = truth_.at(t.t_echo_s);
    Eigen::Quaterniond g = (pose.q_scanner_from_object * q_ref_.conjugate()).normalized();
    shift_ = translation(pose) - g.toRotationMatrix() * t_ref_;
    return g;
  }
  std::string name() const override { return "truth"; }
  bool six_dof() const override { return true; }
  Eigen::Vector3d shift_mm() const override { return shift_; }

 private:
  Eigen::Vector3d translation(const phantoms::Pose& pose) const {
    return phantoms::translation_about_isocentre(pose, truth_.centre_mm());
  }
  phantoms::Trajectory truth_;
  Eigen::Quaterniond q_ref_;
  Eigen::Vector3d t_ref_;
  Eigen::Vector3d shift_ = Eigen::Vector3d::Zero();
};

class FileCorrection final : public OrientationSource {
 public:
  explicit FileCorrection(const std::string& path)
      : g_(phantoms::read_motion_csv(path)), path_(path) {}
  Eigen::Quaterniond rotation(const TrTiming& t) override {
    return g_.at(t.t_echo_s).q_scanner_from_object;
  }
  std::string name() const override { return path_; }

 private:
  phantoms::Trajectory g_;
  std::string path_;
};

}  // namespace

int parse_dof(const std::string& text) {
  if (text == "3") return 3;
  if (text == "6") return 6;
  throw bad_input("--dof: '" + text + "' is not 3 (rotation) or 6 (rotation and FOV shift)");
}

std::unique_ptr<OrientationSource> make_no_correction() { return std::make_unique<NoCorrection>(); }

std::unique_ptr<OrientationSource> make_truth_correction(const phantoms::Trajectory& truth,
                                                         double t0_s) {
  return std::make_unique<TruthCorrection>(truth, t0_s);
}

std::unique_ptr<OrientationSource> make_file_correction(const std::string& csv_path) {
  return std::make_unique<FileCorrection>(csv_path);
}

std::unique_ptr<OrientationSource> make_orientation_source(const std::string& spec,
                                                           const phantoms::Trajectory& truth,
                                                           double t0_s) {
  if (spec == "none") return make_no_correction();
  if (spec == "truth") return make_truth_correction(truth, t0_s);
  if (spec.size() > 4 && spec.substr(spec.size() - 4) == ".csv") return make_file_correction(spec);
  throw bad_input("correction: '" + spec + "' is not none, truth or a FILE.csv");
}

}  // namespace pmc::seqsim
