#pragma once
/// @file
/// The reference response: the whole structure (no specimen, p = 0), solved accurately, so a virtual
/// RTHS can be compared with what the hybrid test is meant to reproduce.

#include <vector>

#include "model/structure.hpp"
#include "simulation/ground_motion.hpp"

namespace rths::simulation {

/// Displacement and velocity of the whole structure at the record's samples.
struct ReferenceResponse {
  double time_step_s = 0.0;
  std::vector<double> displacement;  ///< x(k dt) [m when the record is in m/s^2]
  std::vector<double> velocity;      ///< x'(k dt) [m/s]
  double PeakDisplacement() const;
};

/// Solves @f$ \ddot x + 2\xi\omega_n \dot x + \omega_n^2 x = -\ddot x_g(t) @f$ (Eq. 10 with the
/// whole stiffness numerical) from rest, with the fixed-step fifth-order Dormand-Prince scheme --
/// Simulink's ode5, the solver of the paper's Section 5.1 -- at the record's time step, the
/// excitation interpolated linearly between samples (as Simulink's From Workspace block does).
/// Global error O(dt^5) for the integration itself; the interpolation of the record is the
/// dominant error for a smooth excitation, O(dt^2).
ReferenceResponse SolveReferenceResponse(const model::Structure& structure, const GroundMotion& motion);

}  // namespace rths::simulation
