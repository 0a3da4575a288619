#pragma once
// The preconditioned conjugate-gradient iteration, once, for both implicit lubrication solves
// (squeeze_lubrication: the fused SIMD passes over 4-double particle vectors; tangential_
// lubrication: the log-order terms over 6 velocities per particle). Each solve supplies its
// vectors and passes as an Ops object, so it keeps its own fusions and the same bits:
//
//   double product(bool first, double beta)  s = z (first) or s = z + beta s, then q = A s;
//                                            returns s . q (a pass may form s while it goes)
//   double advance(double alpha)             x += alpha s, r -= alpha q; returns |r|^2 (a pass may
//                                            precondition r into z as it goes)
//   double precondition()                    z = P^-1 r unless advance already did; returns r . z
//
// The caller sets up x, r and z (z = P^-1 r: the first direction) and passes rz = r . z; the
// iteration stops when |r|^2 <= goal2 or after max_iterations. Returns the iterations taken;
// res2 holds the last |r|^2 (unchanged when none was taken).
namespace grains::lub {

template <class Ops>
int preconditioned_cg(Ops& ops, double rz, double goal2, int max_iterations, double& res2) {
  int it = 0;
  double beta = 0;
  bool first = true;
  while (it < max_iterations) {
    const double sas = ops.product(first, beta);
    const double alpha = rz / sas;
    res2 = ops.advance(alpha);
    ++it;
    if (res2 <= goal2) break;
    const double rz_new = ops.precondition();
    beta = rz_new / rz;
    rz = rz_new;
    first = false;
  }
  return it;
}

}  // namespace grains::lub
