#pragma once
/// @file
/// The exact sampled-data loop and margin of any RTHS loop (model::LoopDescription): an actuator
/// of any order with a transport delay of whole and fractional samples, any C(z), an SDOF
/// structure (central difference or Newmark) or an MDOF numerical substructure (central
/// difference on its matrices), and the two timing conventions of `[sampled_data]`.
///
/// Conventions (model::SampledDataConventions):
/// - computation_delay_steps d: the command for sample k+1 is computed from the force measured at
///   sample k - d (d = 0: x_{k+1} from f_k, the loop of stability/sampled_data_margin.hpp).
/// - specimen_force "reconstructed": the force rebuilt from backward differences of the achieved
///   displacement samples (SDOF: model::SpecimenForceFilter; MDOF: Z_e's k, c, m on the
///   displacement, its first and its second backward difference). "measured": the physical
///   specimen's exact force Z_e(s) x_m(t) on the continuous achieved displacement, sampled at each
///   k T just before the new command takes effect, i.e. the ZOH of G(s) Z_e(s) e^{-s tau}. That
///   force exists as a function only when deg Z_e <= the actuator's relative degree (otherwise it
///   holds impulses at the command steps); other loops are refused.

#include <optional>
#include <string>

#include "lti/transfer_function.hpp"
#include "model/loop_description.hpp"
#include "model/structure.hpp"
#include "model/substructure_integrator.hpp"
#include "stability/sampled_data_margin.hpp"

namespace rths::stability {

/// Options of the sampled-data analysis of any loop.
struct LoopSampledDataOptions {
  double sample_rate_hz = 2000.0;  // controller rate 1/T [Hz], > 0
  /// SDOF integrator of the numerical substructure; MDOF loops use the central difference only.
  model::IntegrationScheme scheme = model::IntegrationScheme::kCentralDifference;
  model::SampledDataConventions conventions;  // computation delay (>= 0 samples) and specimen force
  void Validate() const;
};

/// One sentence naming both conventions, for reports and JSON.
std::string DescribeConventions(const model::SampledDataConventions& conventions);

/// The SDOF loop @f$ \chi(z; p) = z^d Q(z; p) C_d M_d + p\, z Z(z) C_n M_n @f$ with
/// M = G_{zoh,\tau} N_d (reconstructed) or the ZOH of G N e^{-s tau} (measured), N the specimen
/// polynomial of model::SpecimenPolynomial. With d = 0, reconstructed and Eq. 1 without delay it
/// is BuildSampledDataLoop's loop. `compensator` discrete at the same rate, or empty (none).
SampledDataLoop BuildSdofSampledDataLoop(const lti::TransferFunction& actuator, double delay_s, const model::Structure& structure,
                                         model::SpecimenTerm term, const std::optional<lti::TransferFunction>& compensator,
                                         const LoopSampledDataOptions& options = {});

/// The MDOF loop: the central difference on the numerical substructure (M_n, C_n, K_n) (the
/// structure minus the nominal specimen at the interface DOF i) gives x_{k+1} = z [Q(z)^{-1}]_{ii} u,
/// Q(z) = M_n (z-1)^2/T^2 + C_n (z^2-1)/(2T) + K_n z, so
/// @f$ \chi(z; \lambda) = z^d \det Q\, C_d M_d + \lambda\, z^2 \mathrm{adj}_{ii} Q\, C_n M_n @f$ with
/// M the force per unit command (reconstructed: G_{zoh,\tau} (k + c \nabla/T + m \nabla^2/T^2),
/// \nabla = 1 - z^{-1}; measured: the ZOH of G Z_e e^{-s tau}). The w images come from
/// det((1-w)^2 Q) = det((4M_n/T^2 - K_n) w^2 + (2C_n/T) w + K_n) directly.
SampledDataLoop BuildMdofSampledDataLoop(const lti::TransferFunction& actuator, double delay_s, const model::MdofStructure& structure,
                                         const lti::Polynomial& impedance, const std::optional<lti::TransferFunction>& compensator,
                                         const LoopSampledDataOptions& options = {});

/// The largest scale in [0, scale_max] with chi(z; lambda) Schur-stable for every scale below it
/// (ComputeSampledDataMargin on the loop with B scaled by scale_max): `ratio` holds the scale.
SampledDataMargin ComputeSampledDataScaleMargin(const SampledDataLoop& loop, double scale_max);

}  // namespace rths::stability
