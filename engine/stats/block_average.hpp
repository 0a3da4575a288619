#pragma once
// Mean and standard error of a correlated time series by block averaging (Flyvbjerg &
// Petersen 1989), with the block length chosen by the criterion of Lee, Ng & Needs (2011):
// the smallest block length B with B^3 > 2 n (SE_B / SE_1)^4.
#include <vector>

namespace grains {

struct BlockLevel {
  long block_size;
  long blocks;
  double stderr_;
};

struct BlockEstimate {
  double mean = 0;
  double stderr_ = 0;           // standard error of the mean
  double inefficiency = 1;      // g = (SE_B / SE_1)^2: samples per independent sample
  double effective_samples = 0; // n / g
  long samples = 0;
  long block_size = 1;          // the chosen block length, in samples
  bool converged = false;       // false when no block length met the criterion (too short a series)
  std::vector<BlockLevel> levels;
};

BlockEstimate block_average(const std::vector<double>& x);

// Ratio of means R = <a>/<b> (e.g. mu = <Sigma_xy>/<Sigma_yy>): the error comes from block
// averaging the linearised series (a - R b)/<b> (delta method), which carries the
// correlation between a and b.
BlockEstimate ratio_block_average(const std::vector<double>& a, const std::vector<double>& b);

// Inertial number I = <gdot> / sqrt(<Sigma_yy>) the same way (delta method).
BlockEstimate inertial_number_block_average(const std::vector<double>& shear_rate, const std::vector<double>& syy);

}  // namespace grains
