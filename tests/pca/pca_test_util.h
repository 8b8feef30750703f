// Helpers shared by the PCA tests: synthetic takes and random rigid motions.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <random>
#include <string>
#include <vector>

#include "rigcast/take/marker_take.h"

namespace rigcast::test {

inline std::vector<std::string> marker_names(int m, const std::string& prefix = "M") {
  std::vector<std::string> names;
  for (int i = 0; i < m; ++i) names.push_back(prefix + std::to_string(i));
  return names;
}

// A take holding `positions` (3M x n, mm); validity from finiteness.
inline MarkerTake take_from(std::vector<std::string> names, const Eigen::MatrixXd& positions) {
  MarkerTake take = make_empty_take(std::move(names), static_cast<int>(positions.cols()));
  take.rate_hz = 100;
  take.positions = positions;
  update_validity(take);
  return take;
}

inline Eigen::Matrix3d random_rotation(std::mt19937_64& rng, double max_angle_rad = 3.14159) {
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(-max_angle_rad, max_angle_rad);
  const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  return Eigen::AngleAxisd(u(rng), axis).toRotationMatrix();
}

inline Eigen::MatrixXd gaussian(std::mt19937_64& rng, Eigen::Index rows, Eigen::Index cols,
                                double sigma = 1.0) {
  std::normal_distribution<double> g(0.0, sigma);
  Eigen::MatrixXd out(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) out(i, j) = g(rng);
  return out;
}

}  // namespace rigcast::test
