#include "modeling/bundle_adjustment.h"

#include <cmath>
#include <limits>
#include <thread>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Dense>

#include "io/error.h"
#include "io/options.h"
#include "io/progress.h"

namespace aerograsp {
namespace {

struct ReprojectionCost {
  ReprojectionCost(double x, double y, double f, double cx, double cy, double shift, double sigma)
      : x(x), y(y), f(f), cx(cx), cy(cy), shift(shift), w(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* cam, const T* point, T* residual) const {
    T p[3];
    ceres::AngleAxisRotatePoint(cam, point, p);
    p[0] += cam[3] - T(shift);
    p[1] += cam[4];
    p[2] += cam[5];
    if (p[2] <= T(1e-6)) {
      residual[0] = T(1e3);
      residual[1] = T(1e3);
      return true;
    }
    residual[0] = T(w) * (T(f) * p[0] / p[2] + T(cx) - T(x));
    residual[1] = T(w) * (T(f) * p[1] / p[2] + T(cy) - T(y));
    return true;
  }

  double x, y, f, cx, cy, shift, w;
};

class CancelCallback : public ceres::IterationCallback {
 public:
  explicit CancelCallback(Progress* p) : progress_(p) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    return progress_ && progress_->cancelled() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }

 private:
  Progress* progress_;
};

std::vector<double> PackPose(const Rigid3& T) {
  std::vector<double> v(6);
  const Eigen::Matrix3d R = T.linear();
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(R.data()), v.data());
  v[3] = T.translation().x();
  v[4] = T.translation().y();
  v[5] = T.translation().z();
  return v;
}

Rigid3 UnpackPose(const double* v) {
  Eigen::Matrix3d R;
  ceres::AngleAxisToRotationMatrix(v, ceres::ColumnMajorAdapter3x3(R.data()));
  Rigid3 T = Rigid3::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(v[3], v[4], v[5]);
  return T;
}

}  // namespace

bool BundleOptions::Check(std::string* error) const { return CheckRegistered(*this, error); }

void BundleOptions::Register(OptionRegistry* r) {
  r->AddChoice("ba.mode", &mode,
               "Bundle adjustment: full stereo rig (metric) or the paper's left-only + SVD scale");
  r->Add("ba.loss_px", &loss_px, "Huber loss scale, px").Range(0.05, 50);
  r->Add("ba.max_reproj_px", &max_reproj_px, "Outlier threshold between the two passes, px")
      .Range(0.1, 50);
  r->Add("ba.max_iterations", &max_iterations, "Solver iterations per pass").Range(1, 10000);
  r->Add("ba.num_threads", &num_threads, "Solver threads (0 = all cores)").Range(0, 256);
}

double BundleProblem::ReprojectionError(const Observation& o) const {
  const Eigen::Vector3d p = left_rect_from_world[static_cast<size_t>(o.frame)] *
                            point_in_world[static_cast<size_t>(o.point)];
  const double shift = o.camera == 1 ? baseline_m : 0.0;
  if (p.z() <= 1e-9) return 1e6;
  const double u = f * (p.x() - shift) / p.z() + cx, v = f * p.y() / p.z() + cy;
  return std::hypot(u - o.x, v - o.y);
}

double BundleProblem::RmsError() const {
  double sum = 0;
  size_t n = 0;
  for (const auto& o : observations) {
    if (!o.active) continue;
    const double e = ReprojectionError(o);
    sum += e * e;
    ++n;
  }
  return n ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
}

std::vector<Eigen::Matrix3d> PointCovariances(const BundleProblem& problem) {
  const size_t n = problem.point_in_world.size();
  std::vector<Eigen::Matrix3d> information(n, Eigen::Matrix3d::Zero());
  std::vector<int> count(n, 0);
  double weighted_sq = 0;
  size_t num_active = 0;
  for (const auto& o : problem.observations) {
    if (!o.active) continue;
    const Rigid3& left_rect_from_world = problem.left_rect_from_world[static_cast<size_t>(o.frame)];
    const Eigen::Vector3d p =
        left_rect_from_world * problem.point_in_world[static_cast<size_t>(o.point)];
    if (p.z() <= 1e-9) continue;
    const double x = p.x() - (o.camera == 1 ? problem.baseline_m : 0.0), z = p.z();
    Eigen::Matrix<double, 2, 3> d_pixel_d_cam;
    d_pixel_d_cam << problem.f / z, 0, -problem.f * x / (z * z), 0, problem.f / z,
        -problem.f * p.y() / (z * z);
    const Eigen::Matrix<double, 2, 3> J = d_pixel_d_cam * left_rect_from_world.linear();
    information[static_cast<size_t>(o.point)] += J.transpose() * J / (o.sigma * o.sigma);
    ++count[static_cast<size_t>(o.point)];
    const double w = problem.WeightedError(o);
    weighted_sq += w * w;
    ++num_active;
  }
  const double variance_factor = num_active ? weighted_sq / static_cast<double>(num_active) : 1.0;
  std::vector<Eigen::Matrix3d> out(
      n, Eigen::Matrix3d::Constant(std::numeric_limits<double>::infinity()));
  for (size_t i = 0; i < n; ++i) {
    if (count[i] < 2) continue;
    Eigen::FullPivLU<Eigen::Matrix3d> lu(information[i]);
    if (!lu.isInvertible()) continue;
    out[i] = variance_factor * lu.inverse();
  }
  return out;
}

double LargestSigma(const Eigen::Matrix3d& covariance) {
  if (!covariance.allFinite()) return std::numeric_limits<double>::infinity();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(covariance, Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(0.0, eig.eigenvalues().maxCoeff()));
}

BundleReport AdjustBundle(BundleProblem* problem, const BundleOptions& options,
                          Progress* progress) {
  BundleReport report;
  const bool stereo = options.mode == BundleMode::kStereo;
  for (auto& o : problem->observations) {
    if (!stereo && o.camera == 1) o.active = false;
  }
  report.rms_before_px = problem->RmsError();
  std::vector<std::vector<double>> poses;
  for (const auto& T : problem->left_rect_from_world) poses.push_back(PackPose(T));

  for (int pass = 0; pass < 2; ++pass) {
    ceres::Problem::Options problem_options;
    problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem ceres_problem(problem_options);
    ceres::LossFunction* loss = new ceres::HuberLoss(options.loss_px);
    std::vector<char> used_frame(poses.size(), 0);
    for (const auto& o : problem->observations) {
      if (!o.active) continue;
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 6, 3>(
          new ReprojectionCost(o.x, o.y, problem->f, problem->cx, problem->cy,
                               o.camera == 1 ? problem->baseline_m : 0, o.sigma));
      ceres_problem.AddResidualBlock(cost, loss, poses[static_cast<size_t>(o.frame)].data(),
                                     problem->point_in_world[static_cast<size_t>(o.point)].data());
      used_frame[static_cast<size_t>(o.frame)] = 1;
    }
    if (ceres_problem.NumResidualBlocks() == 0) throw Error("bundle adjustment: no observations");
    if (used_frame[0]) ceres_problem.SetParameterBlockConstant(poses[0].data());
    if (!stereo && poses.size() > 1 && used_frame[1]) {
      // Hold the largest translation coordinate of frame 1: fixes the free scale.
      int axis = 3;
      for (int k = 4; k < 6; ++k) {
        if (std::abs(poses[1][static_cast<size_t>(k)]) >
            std::abs(poses[1][static_cast<size_t>(axis)]))
          axis = k;
      }
      ceres_problem.SetManifold(poses[1].data(), new ceres::SubsetManifold(6, {axis}));
    }
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::SPARSE_SCHUR;
    solver.max_num_iterations = options.max_iterations;
    solver.num_threads = options.num_threads > 0
                             ? options.num_threads
                             : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
    solver.function_tolerance = 1e-8;
    solver.logging_type = ceres::SILENT;
    CancelCallback cancel(progress);
    solver.callbacks.push_back(&cancel);
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &ceres_problem, &summary);
    if (progress && progress->cancelled()) throw CancelledError();
    report.iterations += static_cast<int>(summary.iterations.size());
    report.termination = ceres::TerminationTypeToString(summary.termination_type);
    for (size_t k = 0; k < poses.size(); ++k)
      problem->left_rect_from_world[k] = UnpackPose(poses[k].data());
    if (pass == 0) {
      for (auto& o : problem->observations) {
        if (o.active && problem->WeightedError(o) > options.max_reproj_px) {
          o.active = false;
          ++report.removed_observations;
        }
      }
    }
  }
  for (const auto& o : problem->observations) report.num_observations += o.active ? 1 : 0;
  report.rms_after_px = problem->RmsError();
  return report;
}

StereoScaleFit FitScaleToStereo(
    const BundleProblem& problem,
    const std::vector<std::vector<std::pair<int, Eigen::Vector3d>>>& stereo_points) {
  StereoScaleFit best;
  best.score_m = std::numeric_limits<double>::max();
  for (size_t k = 0; k < stereo_points.size(); ++k) {
    std::vector<Eigen::Vector3d> model, measured;
    for (const auto& [point, p_cam] : stereo_points[k]) {
      model.push_back(problem.point_in_world[static_cast<size_t>(point)]);
      measured.push_back(p_cam);
    }
    if (model.size() < 6) continue;
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
    double s = 1;
    if (!FitSimilarity(model, measured, true, &R, &t, &s)) continue;
    best.frame_scales.push_back(s);
    double score = 0;
    for (size_t i = 0; i < model.size(); ++i) score += (s * R * model[i] + t - measured[i]).norm();
    score /= static_cast<double>(model.size());
    if (score < best.score_m) {
      best.frame = static_cast<int>(k);
      best.scale = s;
      best.score_m = score;
      best.num_points = static_cast<int>(model.size());
    }
  }
  if (best.frame < 0) best.score_m = 0;
  return best;
}

}  // namespace aerograsp
