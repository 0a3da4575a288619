#pragma once
// std::visit over a variant with one lambda per alternative: a visit that misses an alternative
// does not compile, which is how a new protocol finds every place that must answer for it.
namespace grains {

template <class... F> struct Overloaded : F... {
  using F::operator()...;
};

}  // namespace grains
