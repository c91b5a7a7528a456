#pragma once
/// @file
/// The true envelope of the Eq. 13 box: @f$ r(\omega) = \max_{a \in \text{box}} |G_a(j\omega)/G_0(j\omega) - 1| @f$
/// over the whole box (vertices, edges and interior), with a certified upper bound.

#include <array>
#include <string>

#include "model/servo_model.hpp"
#include "uncertainty/weight.hpp"

namespace rths::uncertainty {

/// Options of BoxEnvelope.
struct BoxEnvelopeOptions {
  double relative_tolerance = 1e-2;  // stop when (upper - lower) <= relative_tolerance * upper, > 0 (the weight is then at most 1 % above the true envelope)
  int max_boxes = 20000;             // budget of sub-boxes per frequency, >= 1
  void Validate() const;
};

/// How BoxEnvelope ended at one frequency.
enum class BoxEnvelopeStatus {
  kCertified,        ///< upper - lower within the tolerance
  kBudgetExhausted,  ///< the upper bound is proven but looser than the tolerance
  kUnbounded,        ///< a plant of the box has a pole at j w: no finite bound
};
std::string to_string(BoxEnvelopeStatus status);

/// The envelope at one frequency.
struct BoxEnvelopePoint {
  double lower = 0.0;  ///< |G_a/G_0 - 1| of the plant `worst` (attained)
  double upper = 0.0;  ///< proven: no plant of the box exceeds it
  std::array<double, 4> worst{};  ///< {a3, a2, a1, a0} attaining `lower`
  bool at_vertex = false;         ///< the worst plant is a vertex
  int boxes = 0;
  BoxEnvelopeStatus status = BoxEnvelopeStatus::kCertified;
};

/// G_a = a0/(s^4 + a3 s^3 + a2 s^2 + a1 s + a0) gives G_a/G_0 - 1 = E(a)/(a0_0 D(a)) with
/// E = a0 D_0 - a0_0 D(a) and D(a) both affine in the coefficients, so on a sub-box each is its
/// centre plus sum_i u_i e_i exactly (u in [-1, 1]^4): |E| <= |E_c| + sum|e_i|, |D| >= |D_c| -
/// sum|d_i|. Branch and bound splits the sub-box with the largest upper bound; the lower bound is
/// the best plant met (the 16 vertices first, then sub-box centres).
BoxEnvelopePoint BoxEnvelope(const model::ParameterBox& box, double omega_rad_s, const BoxEnvelopeOptions& options = {});

/// The true envelope as a weight ("box-envelope"): |W(jw)| is BoxEnvelope's certified upper bound
/// at every frequency it is evaluated at, so the weight covers the box there.
Weight BoxEnvelopeWeight(const model::ParameterBox& box, const BoxEnvelopeOptions& options = {});

}  // namespace rths::uncertainty
