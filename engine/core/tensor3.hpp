#pragma once
// A 3x3 tensor as nine numbers, row-major (t[3*a+b]); the virial sums of the pair loop and of
// lubrication, and the stress, are of this type.
#include <array>

namespace grains {

using Tensor3 = std::array<double, 9>;

}  // namespace grains
