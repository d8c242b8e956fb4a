#pragma once

#include <mujoco/mujoco.h>

#include <string>

namespace rltsc_sim {

/// Owns one mjModel and its mjData, loaded from an MJCF file.
///
/// Named accessors throw std::out_of_range naming the missing element, so a
/// task whose MJCF lacks a joint fails at construction, not with garbage.
/// Not thread-safe: one thread at a time.
class Physics {
 public:
  /// Loads and compiles `mjcf_path`. Throws std::runtime_error with MuJoCo's
  /// message and the path if the file is missing or does not compile.
  explicit Physics(const std::string& mjcf_path);
  ~Physics();
  Physics(const Physics&) = delete;
  Physics& operator=(const Physics&) = delete;

  mjModel* model() { return model_; }
  const mjModel* model() const { return model_; }
  mjData* data() { return data_; }
  const mjData* data() const { return data_; }

  int joint_id(const std::string& name) const;
  int body_id(const std::string& name) const;
  int site_id(const std::string& name) const;
  int sensor_id(const std::string& name) const;
  int camera_id(const std::string& name) const;
  int geom_id(const std::string& name) const;

  /// qpos / qvel of a single-dof (hinge or slide) joint.
  double joint_position(int joint) const;
  double joint_velocity(int joint) const;
  void set_joint_position(int joint, double value);

  /// Runs `substeps` mj_step calls, then mj_step1 so that positions, sites
  /// and bodies match the final qpos (mj_step alone leaves them one substep
  /// behind).
  void step(int substeps);
  /// mj_forward with actuation disabled, as resets require.
  void forward_without_actuation();
  /// mj_resetData: qpos0, zero velocities, time 0.
  void reset_data();
  /// Number of active contacts after the last forward pass.
  int contact_count() const { return data_->ncon; }

  const std::string& path() const { return path_; }

 private:
  int named_id(mjtObj type, const std::string& name, const char* kind) const;

  std::string path_;
  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
};

}  // namespace rltsc_sim
