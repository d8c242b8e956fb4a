#pragma once

// Draws an episode's physical parameters (masses, frictions, damping, gains,
// gravity, latency) into a model. Internal to the core library.

#include <mujoco/mujoco.h>

#include <cstdint>
#include <vector>

#include "rltsc_sim/randomization.h"

namespace rltsc_sim {

class PhysicsRandomizer {
 public:
  PhysicsRandomizer(mjModel* model, const PhysicsRandomization& config);

  /// The scales world `world` draws, one per body, geom, dof and actuator,
  /// then the gravity vector: what the state blob records.
  std::vector<double> draw(std::uint64_t world) const;
  /// Sets the model to the defaults times `drawn` (as draw returns it) and
  /// recomputes the constants that depend on them (mj_setConst, which
  /// overwrites `data`: call before the state is set).
  /// std::invalid_argument if `drawn` does not fit this model; nothing changes then.
  void apply(const std::vector<double>& drawn, mjData* data);
  /// The draw that changes nothing (unit scales, the model's gravity).
  std::vector<double> defaults() const;
  /// Control timesteps of latency world `world` draws.
  int draw_latency(std::uint64_t world) const;
  /// The length draw() returns for this model.
  std::size_t drawn_size() const;

 private:
  mjModel* model_;
  PhysicsRandomization config_;
  std::vector<mjtNum> body_mass_, body_inertia_, geom_friction_, dof_damping_, gainprm_, biasprm_;
  mjtNum gravity_[3];
};

}  // namespace rltsc_sim
