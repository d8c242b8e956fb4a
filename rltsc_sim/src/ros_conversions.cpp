#include "rltsc_sim/ros_conversions.h"

#include <sensor_msgs/image_encodings.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace rltsc_sim {
namespace {

std::string name_or(const mjModel* model, mjtObj type, int id, const char* fallback) {
  const char* name = mj_id2name(model, type, id);
  return name && *name ? name : fallback + std::to_string(id);
}

// MuJoCo cameras look along -z with +y up; the REP-103 camera link looks
// along +x with +z up. Columns: the link's axes in MuJoCo camera coordinates.
const mjtNum kCameraToLink[9] = {0, -1, 0, 0, 0, 1, -1, 0, 0};
// Link -> optical frame (z forward, x right, y down), quaternion w, x, y, z.
const mjtNum kLinkToOptical[4] = {0.5, -0.5, 0.5, -0.5};

geometry_msgs::TransformStamped make_transform(const ros::Time& stamp, const std::string& parent,
                                               const std::string& child, const mjtNum pos[3],
                                               const mjtNum quat[4]) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = stamp;
  t.header.frame_id = parent;
  t.child_frame_id = child;
  t.transform.translation.x = pos[0];
  t.transform.translation.y = pos[1];
  t.transform.translation.z = pos[2];
  t.transform.rotation.w = quat[0];
  t.transform.rotation.x = quat[1];
  t.transform.rotation.y = quat[2];
  t.transform.rotation.z = quat[3];
  return t;
}

// The pose of child (world pos/quat) relative to parent (world pos/quat).
void relative_pose(const mjtNum parent_pos[3], const mjtNum parent_quat[4], const mjtNum child_pos[3],
                   const mjtNum child_quat[4], mjtNum pos[3], mjtNum quat[4]) {
  mjtNum inverse[4], offset[3];
  mju_negQuat(inverse, parent_quat);
  mju_sub3(offset, child_pos, parent_pos);
  mju_rotVecQuat(pos, offset, inverse);
  mju_mulQuat(quat, inverse, child_quat);
  mju_normalize4(quat);
}

}  // namespace

std::string FrameNames::body(const mjModel* model, int body) const {
  return body == 0 ? world() : prefix + name_or(model, mjOBJ_BODY, body, "body");
}

std::string FrameNames::camera_link(const mjModel* model, int camera) const {
  return prefix + name_or(model, mjOBJ_CAMERA, camera, "camera") + "_camera_link";
}

std::string FrameNames::camera_optical(const mjModel* model, int camera) const {
  return prefix + name_or(model, mjOBJ_CAMERA, camera, "camera") + "_camera_optical_frame";
}

ros::Time to_ros_time(double sim_seconds) { return ros::Time(std::max(0.0, sim_seconds)); }

sensor_msgs::Image to_image_msg(const Image& image, const ros::Time& stamp, const std::string& frame_id) {
  sensor_msgs::Image msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = frame_id;
  msg.width = image.width;
  msg.height = image.height;
  msg.encoding = sensor_msgs::image_encodings::RGB8;
  msg.is_bigendian = 0;
  msg.step = image.width * 3;
  msg.data = image.rgb;
  return msg;
}

sensor_msgs::CameraInfo make_camera_info(const mjModel* model, int camera, int width, int height,
                                         const ros::Time& stamp, const std::string& frame_id) {
  sensor_msgs::CameraInfo info;
  info.header.stamp = stamp;
  info.header.frame_id = frame_id;
  info.width = width;
  info.height = height;
  info.distortion_model = "plumb_bob";
  info.D.assign(5, 0.0);
  const double fovy = model->cam_fovy[camera] * M_PI / 180.0;
  const double focal = 0.5 * height / std::tan(0.5 * fovy);
  // OpenGL's optical axis passes through the image centre; with pixel centres
  // at integer coordinates (the ROS convention) that is (w - 1) / 2.
  const double cx = 0.5 * (width - 1), cy = 0.5 * (height - 1);
  info.K = {focal, 0, cx, 0, focal, cy, 0, 0, 1};
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info.P = {focal, 0, cx, 0, 0, focal, cy, 0, 0, 0, 1, 0};
  return info;
}

int robot_root_body(const mjModel* model) {
  for (int a = 0; a < model->nu; ++a) {
    if (model->actuator_trntype[a] != mjTRN_JOINT) continue;
    int body = model->jnt_bodyid[model->actuator_trnid[2 * a]];
    while (body > 0 && model->body_parentid[body] != 0) body = model->body_parentid[body];
    if (body > 0) return body;
  }
  return -1;
}

std::vector<geometry_msgs::TransformStamped> make_transforms(const mjModel* model, const mjData* data,
                                                             const ros::Time& stamp, const FrameNames& names,
                                                             TransformSet set) {
  const bool fixed = set == TransformSet::kFixed;
  std::vector<geometry_msgs::TransformStamped> transforms;
  mjtNum pos[3], quat[4];
  for (int body = 1; body < model->nbody; ++body) {
    const bool welded = model->body_jntnum[body] == 0 && model->body_mocapid[body] < 0;
    if (welded != fixed) continue;
    const int parent = model->body_parentid[body];
    relative_pose(data->xpos + 3 * parent, data->xquat + 4 * parent, data->xpos + 3 * body,
                  data->xquat + 4 * body, pos, quat);
    transforms.push_back(
        make_transform(stamp, names.body(model, parent), names.body(model, body), pos, quat));
  }
  for (int camera = 0; camera < model->ncam; ++camera) {
    const bool fixed_camera = model->cam_mode[camera] == mjCAMLIGHT_FIXED;
    if (fixed_camera == fixed) {
      const int body = model->cam_bodyid[camera];
      mjtNum camera_to_world[9], link_to_world[9], link_quat[4];
      mju_copy(camera_to_world, data->cam_xmat + 9 * camera, 9);
      mju_mulMatMat(link_to_world, camera_to_world, kCameraToLink, 3, 3, 3);
      mju_mat2Quat(link_quat, link_to_world);
      // Tracking cameras move relative to their body, so this is computed
      // from world poses rather than taken from the model.
      relative_pose(data->xpos + 3 * body, data->xquat + 4 * body, data->cam_xpos + 3 * camera, link_quat,
                    pos, quat);
      transforms.push_back(
          make_transform(stamp, names.body(model, body), names.camera_link(model, camera), pos, quat));
    }
    if (fixed) {
      const mjtNum zero[3] = {0, 0, 0};
      transforms.push_back(make_transform(stamp, names.camera_link(model, camera),
                                          names.camera_optical(model, camera), zero, kLinkToOptical));
    }
  }
  const int root = robot_root_body(model);
  if (fixed && root > 0) {
    const mjtNum zero[3] = {0, 0, 0}, identity[4] = {1, 0, 0, 0};
    transforms.push_back(make_transform(stamp, names.body(model, root), names.base_link(), zero, identity));
  }
  return transforms;
}

sensor_msgs::JointState make_joint_state(const mjModel* model, const mjData* data, const ros::Time& stamp) {
  sensor_msgs::JointState state;
  state.header.stamp = stamp;
  for (int joint = 0; joint < model->njnt; ++joint) {
    const int type = model->jnt_type[joint];
    if (type != mjJNT_HINGE && type != mjJNT_SLIDE) continue;
    const int dof = model->jnt_dofadr[joint];
    state.name.push_back(name_or(model, mjOBJ_JOINT, joint, "joint"));
    state.position.push_back(data->qpos[model->jnt_qposadr[joint]]);
    state.velocity.push_back(data->qvel[dof]);
    state.effort.push_back(data->qfrc_actuator[dof]);
  }
  return state;
}

rltsc_msgs::EnvironmentSpec to_spec_msg(const EnvironmentSpec& spec, const std::string& camera_frame) {
  rltsc_msgs::EnvironmentSpec msg;
  msg.task = spec.task;
  msg.action_dim = spec.action_dim;
  msg.actuator_names = spec.actuator_names;
  msg.action_low = spec.action_low;
  msg.action_high = spec.action_high;
  msg.state_dim = spec.state_dim;
  msg.image_width = spec.image_width;
  msg.image_height = spec.image_height;
  msg.image_channels = spec.image_channels;
  msg.frame_stack = spec.frame_stack;
  msg.action_repeat = spec.action_repeat;
  msg.control_timestep = spec.control_timestep;
  msg.episode_agent_steps = spec.episode_agent_steps;
  msg.camera_frame_id = camera_frame;
  return msg;
}

Image from_image_msg(const sensor_msgs::Image& msg) {
  Image image;
  if (msg.width == 0 && msg.height == 0 && msg.data.empty()) return image;
  if (msg.encoding != sensor_msgs::image_encodings::RGB8) {
    throw std::invalid_argument("image encoding '" + msg.encoding + "', expected rgb8");
  }
  const std::size_t row = static_cast<std::size_t>(msg.width) * 3;
  if (msg.step < row || msg.data.size() != static_cast<std::size_t>(msg.step) * msg.height) {
    throw std::invalid_argument("image of " + std::to_string(msg.width) + "x" + std::to_string(msg.height) +
                                " with step " + std::to_string(msg.step) + " carries " +
                                std::to_string(msg.data.size()) + " bytes");
  }
  image.width = static_cast<int>(msg.width);
  image.height = static_cast<int>(msg.height);
  image.rgb.resize(row * msg.height);
  for (std::uint32_t r = 0; r < msg.height; ++r) {
    std::copy_n(msg.data.begin() + static_cast<std::size_t>(r) * msg.step, row, image.rgb.begin() + r * row);
  }
  return image;
}

EnvironmentSpec from_spec_msg(const rltsc_msgs::EnvironmentSpec& msg) {
  EnvironmentSpec spec;
  spec.task = msg.task;
  spec.action_dim = msg.action_dim;
  spec.actuator_names = msg.actuator_names;
  spec.action_low = msg.action_low;
  spec.action_high = msg.action_high;
  spec.state_dim = msg.state_dim;
  spec.image_width = msg.image_width;
  spec.image_height = msg.image_height;
  spec.image_channels = msg.image_channels;
  spec.frame_stack = msg.frame_stack;
  spec.action_repeat = msg.action_repeat;
  spec.control_timestep = msg.control_timestep;
  spec.episode_agent_steps = msg.episode_agent_steps;
  return spec;
}

rltsc_msgs::EpisodeStart make_episode_start(const Environment& env, const TimeStep& first,
                                            std::optional<std::uint64_t> seed) {
  rltsc_msgs::EpisodeStart msg;
  msg.header.stamp = to_ros_time(first.sim_time);
  msg.task = env.spec().task;
  msg.action_repeat = env.spec().action_repeat;
  msg.seed = seed ? static_cast<std::int64_t>(*seed) : -1;
  msg.episode_id = first.episode_id;
  msg.image_width = env.spec().image_width;
  msg.image_height = env.spec().image_height;
  msg.camera = env.config().camera;
  msg.state = first.state;
  msg.initial_state = encode_environment_state(env.save_state());
  return msg;
}

EnvironmentState episode_start_state(const rltsc_msgs::EpisodeStart& msg) {
  return decode_environment_state(msg.initial_state);
}

rltsc_msgs::StepRecord make_step_record(const TimeStep& step, const std::vector<double>& action) {
  rltsc_msgs::StepRecord msg;
  msg.header.stamp = to_ros_time(step.sim_time);
  msg.episode_id = step.episode_id;
  msg.step_index = step.step_index;
  msg.action = action;
  msg.state = step.state;
  msg.reward = step.reward;
  msg.discount = step.discount;
  msg.step_type = static_cast<std::uint8_t>(step.step_type);
  return msg;
}

}  // namespace rltsc_sim
