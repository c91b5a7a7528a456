#pragma once
/// @file
/// w-plane images of z polynomials shared by the sampled-data engines (Eq. 1 and any loop).

#include <complex>
#include <vector>

#include "lti/polynomial.hpp"
#include "model/substructure_integrator.hpp"

namespace rths::stability::detail {

/// (1 - w)^n p((1 + w)/(1 - w)): the unit circle of z onto the imaginary axis of w.
lti::Polynomial BilinearToW(const lti::Polynomial& p, int n);

/// A z-polynomial's image in w with its nominal degree n: (1 - w)^n P((1 + w)/(1 - w)).
struct WImage {
  lti::Polynomial p;
  int n = 0;
  WImage operator*(const WImage& o) const { return {p * o.p, n + o.n}; }
  /// The image for a larger nominal degree: times (1 - w)^(m - n).
  lti::Polynomial Padded(int m) const {
    lti::Polynomial out = p;
    for (int i = n; i < m; ++i) out = out * lti::Polynomial{1.0, -1.0};
    return out;
  }
};

/// The image of p with its own degree as nominal degree.
WImage Image(const lti::Polynomial& p);
/// prod (z - exp(p_i T)) in w, without the cancellation of 1 - exp(p_i T) at high sample rates.
WImage DiscretePolesImage(const std::vector<std::complex<double>>& poles, double T);
/// The SDOF substructure's Z and Q in w, from (M, C, K) directly.
void SubstructureImages(const model::SubstructureCoefficients& c, model::IntegrationScheme scheme, double dt, WImage* z, WImage* q);

}  // namespace rths::stability::detail
