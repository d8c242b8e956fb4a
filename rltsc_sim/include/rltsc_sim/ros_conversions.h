#pragma once

// Translations between the simulator core and ROS messages. No node handle
// is needed, so all of this is unit-tested without a master.

#include <geometry_msgs/TransformStamped.h>
#include <rltsc_msgs/EnvironmentSpec.h>
#include <rltsc_msgs/EpisodeStart.h>
#include <rltsc_msgs/StepRecord.h>
#include <ros/time.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>

#include <optional>
#include <string>
#include <vector>

#include "rltsc_sim/environment.h"

namespace rltsc_sim {

/// tf frame names of a model (REP-103 / REP-105 style).
struct FrameNames {
  std::string prefix;  ///< prepended to every frame ("" or e.g. "sim1/")

  std::string world() const { return prefix + "world"; }
  /// The robot's base frame (REP-105): at the robot's root body.
  std::string base_link() const { return prefix + "base_link"; }
  /// The body's MJCF name, or "body<i>" if it has none.
  std::string body(const mjModel* model, int body) const;
  /// Camera link (x forward, y left, z up) and its optical frame
  /// (z forward, x right, y down): "<camera>_camera_link" / "..._optical_frame".
  std::string camera_link(const mjModel* model, int camera) const;
  std::string camera_optical(const mjModel* model, int camera) const;
};

/// A simulated-time stamp; ros::Time cannot hold negative times.
ros::Time to_ros_time(double sim_seconds);

/// rgb8 image message, rows top first.
sensor_msgs::Image to_image_msg(const Image& image, const ros::Time& stamp, const std::string& frame_id);

/// Pinhole model of a MuJoCo camera: fy from the vertical field of view,
/// square pixels, principal point at the image centre, no distortion
/// (plumb_bob with zero D), R identity, P = [K | 0].
sensor_msgs::CameraInfo make_camera_info(const mjModel* model, int camera, int width, int height,
                                         const ros::Time& stamp, const std::string& frame_id);

/// The tf tree of a model is split by what can move: kMoving transforms
/// change with the simulation (published on /tf at every step), kFixed ones
/// never do for a given model (published once on /tf_static).
enum class TransformSet {
  kMoving,  ///< parent -> child of bodies with joints or mocap, body -> camera link of tracking cameras
  kFixed,   ///< parent -> child of welded bodies, body -> fixed camera links, camera link -> optical frame,
            ///< robot root body -> base_link
};

/// The transforms of `set` from the current mjData. Together the two sets
/// hold parent -> child for every body, body -> camera link and camera link
/// -> optical frame for every camera, and root body -> base_link.
std::vector<geometry_msgs::TransformStamped> make_transforms(const mjModel* model, const mjData* data,
                                                             const ros::Time& stamp, const FrameNames& names,
                                                             TransformSet set);

/// The robot's root body: the child of the world whose subtree holds the
/// first actuator's joint; -1 for a model without joint actuators.
int robot_root_body(const mjModel* model);

/// Positions, velocities and actuator forces of the hinge and slide joints.
sensor_msgs::JointState make_joint_state(const mjModel* model, const mjData* data, const ros::Time& stamp);

rltsc_msgs::EnvironmentSpec to_spec_msg(const EnvironmentSpec& spec, const std::string& camera_frame);

/// The episode `env` has just been reset into (seed: the reset's, if any),
/// with its full state for re-simulation.
rltsc_msgs::EpisodeStart make_episode_start(const Environment& env, const TimeStep& first,
                                            std::optional<std::uint64_t> seed);
/// The state carried by an EpisodeStart; std::runtime_error if corrupt.
EnvironmentState episode_start_state(const rltsc_msgs::EpisodeStart& msg);

/// One step's record: the action taken and what it brought.
rltsc_msgs::StepRecord make_step_record(const TimeStep& step, const std::vector<double>& action);

/// The inverse of to_image_msg. Throws std::invalid_argument naming the
/// problem for an encoding other than rgb8 or a data size that does not
/// match width, height and step. An empty message gives an empty Image.
Image from_image_msg(const sensor_msgs::Image& msg);

/// The inverse of to_spec_msg (the camera frame is dropped).
EnvironmentSpec from_spec_msg(const rltsc_msgs::EnvironmentSpec& msg);

}  // namespace rltsc_sim
