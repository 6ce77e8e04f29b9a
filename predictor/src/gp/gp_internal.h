// Private helpers of the GP component: the stationary kernel shapes and their derivatives.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "foresight/predictor/gp.h"

namespace foresight::internal {

/// For squared distances r2 (any shape), writes phi = φ(r/ℓ) and chi = s·χ(r/ℓ)/ℓ², where
/// χ(ρ) = φ'(ρ)/(2ρ), so that ∂(s φ)/∂(r²) = chi and ∂(s φ)/∂ℓ = −2 chi r²/ℓ. phi and chi may
/// not alias r2. Matérn 3/2: φ = (1 + a)e^{−a}, a = √3ρ, χ = −(3/2)e^{−a}; Matérn 5/2:
/// φ = (1 + a + a²/3)e^{−a}, a = √5ρ, χ = −(5/6)(1 + a)e^{−a}; RBF: φ = e^{−ρ²/2}, χ = −φ/2.
template <typename R2, typename Out1, typename Out2>
void EvalStationary(GpKernel kernel, double s, double ell, const R2& r2, Out1& phi, Out2& chi) {
  auto p = phi.array();
  auto c = chi.array();
  const double inv_l2 = 1.0 / (ell * ell);
  switch (kernel) {
    case GpKernel::kMatern32: {
      p = (3.0 * inv_l2 * r2.array()).sqrt();  // a
      c = (-p).exp();                          // e
      p = (1.0 + p) * c;
      c *= -1.5 * s * inv_l2;
      break;
    }
    case GpKernel::kMatern52: {
      p = (5.0 * inv_l2 * r2.array()).sqrt();          // a
      c = (-p).exp();                                  // e
      c = (1.0 + p) * c;                               // (1 + a) e
      p = c * (1.0 + p.square() / (3.0 * (1.0 + p)));  // (1 + a + a²/3) e
      c *= -(5.0 / 6.0) * s * inv_l2;
      break;
    }
    case GpKernel::kRbf: {
      p = (-0.5 * inv_l2 * r2.array()).exp();
      c = (-0.5 * s * inv_l2) * p;
      break;
    }
  }
}

}  // namespace foresight::internal
