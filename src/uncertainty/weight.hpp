#pragma once
/// @file
/// Multiplicative uncertainty weights (Eqs. 3, 14-16).

#include <complex>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model/servo_model.hpp"

namespace rths::uncertainty {

/// Which pole of the nominal servo model sets p in Eq. (14).
enum class PaperWeightPoleRule {
  kLeastDampedPair,    ///< the complex pair of smallest damping ratio (reproduces Eq. 15; NOTES.md)
  kSmallestRealPart,   ///< the pole closest to the imaginary axis, as Eq. (14)'s text reads
};
std::string to_string(PaperWeightPoleRule rule);
PaperWeightPoleRule ParsePaperWeightPoleRule(const std::string& text);

/// Options of PaperWeight.
struct PaperWeightOptions {
  PaperWeightPoleRule pole_rule = PaperWeightPoleRule::kLeastDampedPair;  // which pole gives p
  double gain = 0.85;  // the high-frequency gain of Eq. (14), proposed for a +/-10 % box
};

/// A weight |W(jw)| over frequency. Either a rational transfer function (the paper's, a fitted
/// one) or a non-parametric magnitude (the worst-case vertex envelope).
class Weight {
 public:
  /// A rational weight.
  Weight(std::string name, lti::TransferFunction rational);
  /// A non-parametric weight given by its magnitude [rad/s -> 1].
  Weight(std::string name, std::function<double(double)> magnitude);

  const std::string& name() const { return name_; }
  double Magnitude(double omega_rad_s) const;
  /// Whether |W(jw)| is proven to bound |G(jw)/G_0(jw) - 1| for every plant of the box (at every
  /// frequency it is evaluated at), and a one-line account of what was (not) checked. A weight
  /// that does not cover the box makes a robust margin that is not certified over the box.
  bool covers_box() const { return covers_box_; }
  const std::string& coverage() const { return coverage_; }
  /// The same weight with its coverage stated.
  Weight WithCoverage(bool covers_box, std::string coverage) const;
  /// The rational form, when the weight has one.
  const std::optional<lti::TransferFunction>& rational() const { return rational_; }

 private:
  std::string name_;
  std::optional<lti::TransferFunction> rational_;
  std::function<double(double)> magnitude_;
  bool covers_box_ = false;
  std::string coverage_ = "not checked against the box";
};

/// The pole p of Eq. (14) under a rule: the magnitude of the chosen pole's real part [rad/s].
double PaperWeightPole(const model::ServoModel& servo, PaperWeightPoleRule rule);

/// Eq. (14): @f$ W(s) = \frac{g (s + 1/p)}{s + p} @f$ with g = 0.85; for Eq. (12) this is
/// Eq. (15), @f$ (0.85 s + 3.844\cdot 10^{-3})/(s + 221.11) @f$.
Weight PaperWeight(const model::ServoModel& servo, const PaperWeightOptions& options = {});

/// The pole p of Eq. (14) from any actuator's poles [rad/s].
double PaperWeightPole(const std::vector<std::complex<double>>& poles, PaperWeightPoleRule rule);
/// Eq. (14) for any actuator, from its poles.
Weight PaperWeight(const std::vector<std::complex<double>>& actuator_poles, const PaperWeightOptions& options = {});
/// The envelope @f$ r(\omega) = \max_v |G_v(j\omega)/G(j\omega) - 1| @f$ over a list of plants
/// (the vertices of a named-parameter box; a common transport delay cancels in the ratio, and
/// `extra_delays_s`, when given, is each plant's delay minus the nominal one).
Weight PlantEnvelopeWeight(const std::vector<lti::TransferFunction>& plants, const lti::TransferFunction& nominal,
                           std::string name = "envelope", const std::vector<double>& extra_delays_s = {});
/// The normalised perturbation of Eq. (16) for one plant: @f$ |G_v(j\omega)/G(j\omega) - 1| @f$.
double NormalizedPerturbation(const model::ServoModel& nominal, const model::ServoModel& perturbed, double omega_rad_s);
/// The same for any plant G e^{-s tau} against G0 e^{-s tau0} at `w` [rad/s]:
/// @f$ |G(j\omega) e^{-j\omega(\tau - \tau_0)}/G_0(j\omega) - 1| @f$ (PlantEnvelopeWeight's and the corners' formula).
double NormalizedPerturbation(const lti::TransferFunction& g, double tau_s, const lti::TransferFunction& g0, double tau0_s, double w);

/// The worst-case vertex envelope @f$ r(\omega) = \max_v |G_v(j\omega)/G(j\omega) - 1| @f$ over the
/// 16 vertices of the box, used as a non-parametric weight ("envelope").
Weight VertexEnvelopeWeight(const model::ParameterBox& box);

/// The envelope's value at one frequency, and which vertex attains it.
struct EnvelopePoint {
  double value = 0.0;
  int vertex = 0;
};
EnvelopePoint VertexEnvelope(const model::ParameterBox& box, double omega_rad_s);

}  // namespace rths::uncertainty
