#pragma once
/// @file
/// The normalised perturbations of any loop's actuator over its parameter box, as Fig. 7 draws them
/// for the Eq. 13 box: for a plant G_q e^{-s tau_q} of the box against the nominal G_0 e^{-s tau_0},
/// |G_q(jw) e^{-jw (tau_q - tau_0)} / G_0(jw) - 1|; the corners' envelope (the paper's vertex
/// envelope, Eq. 16, on the Eq. 13 box); and the interior check, how far plants drawn inside the box
/// exceed the corners' envelope (the perturbation is not convex in the parameters, so the corners
/// need not bound it).

#include <cstddef>
#include <vector>

#include "lti/transfer_function.hpp"
#include "model/loop_description.hpp"
#include "uncertainty/envelope_check.hpp"

namespace rths::uncertainty {

/// A loop's nominal actuator and the corners of its box.
struct CornerPerturbations {
  lti::TransferFunction nominal;          ///< G_0 (model::LoopDescription::ActuatorAt)
  double nominal_delay_s = 0.0;           ///< tau_0
  std::vector<model::LoopVertex> corners; ///< model::LoopDescription::Vertices
  /// The normalised perturbation of corner `v` at `w` [rad/s].
  double At(std::size_t v, double w) const;
  /// The largest over the corners at `w` [rad/s].
  double Envelope(double w) const;
};

/// The corners of `loop`'s box (SDOF or MDOF: the actuator's only). Throws std::invalid_argument,
/// naming the loop, when nothing is uncertain.
CornerPerturbations MakeCornerPerturbations(const model::LoopDescription& loop);

/// Draws options.samples parameter points uniformly in `loop`'s box (each parameter independently
/// over [lower, upper], std::mt19937_64 seeded with options.seed) and reports the frequencies of
/// the log grid where one of them exceeds the corners' envelope by more than the relative
/// tolerance, with the excess; EnvelopeExcess::parameters holds the sample attaining it. Throws
/// std::invalid_argument for bad options or when nothing is uncertain.
InteriorCheckSummary CheckCornerEnvelopeInterior(const model::LoopDescription& loop, const InteriorCheckOptions& options = {});

}  // namespace rths::uncertainty
